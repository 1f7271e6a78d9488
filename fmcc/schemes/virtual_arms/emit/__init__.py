"""The emit stage: typed contexts (contexts.py), one frozen dataclass per kind of generated file, and the generated directory (generate.py)."""
