"""The virtual-arm templates' typed data (fmcc/schemes/virtual_arms/emit/contexts.py):
each template renders one frozen dataclass, a misspelt field is an error in
Python, and a template that reads a field its context lacks fails to render."""

from __future__ import annotations

import dataclasses

import jinja2
import pytest

from fmcc.codegen.render import typed_renderer
from fmcc.schemes.virtual_arms.emit import generate as codegen
from fmcc.schemes.virtual_arms.emit.contexts import ControllerHeader, HarnessConfig, varm_contexts
from fmcc.schemes.virtual_arms.pipeline import plan_harness
from fmcc.schemes.virtual_arms.scheme import analyse

from conftest import ROOT


@pytest.fixture(scope="module")
def contexts():
    analysed = analyse(ROOT / "specs" / "planar3_fig3a.yaml")
    return varm_contexts(analysed.derived, plan_harness(analysed), codegen.casadi_calls(analysed.derived))


def test_every_context_is_a_frozen_dataclass(contexts):
    for field in dataclasses.fields(contexts):
        context = getattr(contexts, field.name)
        assert dataclasses.is_dataclass(context), field.name
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(context, dataclasses.fields(context)[0].name, None)


def test_a_misspelt_field_is_a_type_error(contexts):
    fields = dataclasses.asdict(contexts.harness_config)
    with pytest.raises(TypeError):
        HarnessConfig(**{**fields, "record_evry": fields.pop("record_every")})


def test_a_template_reading_a_missing_field_fails_to_render(contexts):
    """controller.h.jinja reads ``arms``: a header context without it (here
    the config's, which has none) is refused, not rendered as empty C."""
    render = typed_renderer("virtual_arms", "{template}", {})
    with pytest.raises(jinja2.UndefinedError):
        render("controller.h.jinja", "x.h", contexts.harness_config)
    assert isinstance(contexts.controller_header, ControllerHeader)


def test_the_harness_config_carries_the_plan(contexts):
    config = contexts.harness_config
    assert (config.m, config.n, config.checkpoints) == (3, 1, len(contexts.harness_data.checkpoints))
    assert contexts.harness_data.columns[0] == '"t"' and len(contexts.harness_data.columns) == 2 + 2 * 3 + 1 + 2
