"""The JSON Schema of the spec format, built from the pydantic models, so
that editors (yaml-language-server) validate and complete a spec; committed
as ``schema/fmcc-spec.schema.json`` and named by every example spec's first
line. A second spec scheme joins it here (as ``oneOf`` of the models)."""

from __future__ import annotations

from fmcc.spec.models import Spec

SCHEMA_FILE = "schema/fmcc-spec.schema.json"
#: the first line of every example spec (specs/ is beside schema/)
SCHEMA_COMMENT = "# yaml-language-server: $schema=../schema/fmcc-spec.schema.json"


def json_schema() -> dict:
    """The schema document: the models' schema with its dialect named."""
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", **Spec.model_json_schema()}
