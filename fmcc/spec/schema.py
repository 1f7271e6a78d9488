"""The JSON Schema of the spec format, built from the pydantic models, so
that editors (yaml-language-server) validate and complete a spec; committed
as ``schema/fmcc-spec.schema.json`` and named by every example spec's first
line. A spec is of one of the registered schemes (:mod:`fmcc.schemes`),
told apart by its ``scheme`` key; the caller passes their models, so that
the spec layer imports no scheme."""

from __future__ import annotations

import pydantic
from pydantic.json_schema import models_json_schema

SCHEMA_FILE = "schema/fmcc-spec.schema.json"
#: the first line of every example spec (specs/ is beside schema/)
SCHEMA_COMMENT = "# yaml-language-server: $schema=../schema/fmcc-spec.schema.json"


def json_schema(models: list[type[pydantic.BaseModel]]) -> dict:
    """The schema document: one of ``models`` (the schemes' spec models, in
    the registry's order), with its dialect named."""
    refs, definitions = models_json_schema([(model, "validation") for model in models],
                                           ref_template="#/$defs/{model}")
    return {"$schema": "https://json-schema.org/draft/2020-12/schema",
            "title": "fmcc spec",
            "oneOf": [refs[(model, "validation")] for model in models],
            **definitions}
