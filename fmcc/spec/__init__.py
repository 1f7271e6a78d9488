"""Shared: reading a spec (YAML with locations, --set, validation), expressions, field types and the JSON Schema."""
