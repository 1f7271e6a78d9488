"""The emit stage of the function-mode scheme: typed contexts, one frozen
dataclass per kind of generated file, that the templates only fill in."""
