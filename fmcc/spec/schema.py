"""The JSON Schema of the spec format, built from the pydantic models, so
that editors (yaml-language-server) validate and complete a spec; committed
as ``schema/fmcc-spec.schema.json`` and named by every example spec's first
line. A spec is one of the two schemes: the function-based one
(:class:`fmcc.spec.models.Spec`) or the virtual-arm one
(:class:`fmcc.varm.models.VarmSpec`, told apart by its ``scheme`` key, which
the other forbids)."""

from __future__ import annotations

from pydantic.json_schema import models_json_schema

from fmcc.spec.models import Spec
from fmcc.varm.models import VarmSpec

SCHEMA_FILE = "schema/fmcc-spec.schema.json"
#: the first line of every example spec (specs/ is beside schema/)
SCHEMA_COMMENT = "# yaml-language-server: $schema=../schema/fmcc-spec.schema.json"
#: the schemes, in the order of the schema's ``oneOf``
SCHEMES = (Spec, VarmSpec)


def json_schema() -> dict:
    """The schema document: one of the schemes' models, with its dialect named."""
    refs, definitions = models_json_schema([(model, "validation") for model in SCHEMES],
                                           ref_template="#/$defs/{model}")
    return {"$schema": "https://json-schema.org/draft/2020-12/schema",
            "title": "fmcc spec",
            "oneOf": [refs[(model, "validation")] for model in SCHEMES],
            **definitions}
