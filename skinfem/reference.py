"""The scene reference, generated from the schema: every section's docstring and a table of its fields (type,
default, allowed values, meaning from the field's docstring). ``python3 -m skinfem.reference > scene.md``; the
docs build calls :func:`markdown`."""

from __future__ import annotations

import inspect
import re
import typing

from pydantic import BaseModel
from pydantic_core import PydanticUndefined

from . import scene as schema

#: The sections in the order of a scene file, with the TOML table each is read from.
SECTIONS = [("", schema.Scene), ("skin", schema.Skin), ("[[skin.layers]]", schema.Layer),
            ("[[skin.layers.prony]]", schema.PronyTerm), ("cohesive", schema.Cohesive),
            ("cohesive.layers.<name>", schema.LayerFracture), ("needle", schema.Needle),
            ("motion", schema.PrescribedMotion), ("motion", schema.ImpactMotion),
            ("contact", schema.Contact), ("mesh", schema.Mesh), ("solver", schema.Solver),
            ("output", schema.Output)]

_BOUNDS = {"gt": "> {}", "ge": ">= {}", "lt": "< {}", "le": "<= {}", "min_length": "at least {} items",
           "max_length": "at most {} items"}


def _type(annotation) -> str:
    origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    if origin is typing.Annotated:  # a tagged union's member, or the union itself
        return _type(args[0])
    if origin is typing.Literal:
        return "one of " + ", ".join(f"`{a!r}`".replace("'", '"') for a in args)
    if origin in (typing.Union, getattr(__import__("types"), "UnionType", None)):
        parts = list(dict.fromkeys(_type(a) for a in args if a is not type(None)))
        return " or ".join(parts) + (" or none" if type(None) in args else "")
    if origin is list:
        return f"list of {_type(args[0])}"
    if origin is dict:
        return f"table of {_type(args[1])}"
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return "table"
    return getattr(annotation, "__name__", str(annotation))


def _default(field) -> str:
    if field.default_factory is not None:
        made = field.default_factory()
        if isinstance(made, BaseModel):
            return "(section defaults)"
        if isinstance(made, list) and made and isinstance(made[0], BaseModel):
            return "the paper's layers"
        return f"`{made!r}`"
    if field.default is PydanticUndefined:
        return "required"
    if field.default is None:
        return "none"
    return f"`{field.default!r}`".replace("'", '"')


def _allowed(field) -> str:
    out = []
    text_field = "str" in _type(field.annotation)
    for m in field.metadata:
        for key, text in _BOUNDS.items():
            if getattr(m, key, None) is not None:
                value = getattr(m, key)
                shown = text.format(f"{value:g}" if isinstance(value, float) else value)
                out.append(shown.replace("items", "characters") if text_field else shown)
    return ", ".join(out)


def _doc(model) -> str:
    """The section's docstring as Markdown: reST literals and cross-reference roles as code."""
    text = inspect.cleandoc(model.__doc__ or "").replace("``", "`")
    return re.sub(r":(?:func|mod|class|meth|data):`~?([^`]+)`", r"`\1`", text)


def markdown() -> str:
    """The reference as Markdown (MyST)."""
    lines = ["# Scene reference", "",
             "Generated from the schema (`skinfem/scene.py`): the field docstrings are the one source. Units are in "
             "the key names (mm, MPa, s, N, J/m^2, t/mm^3). Every value is checked before any mesh is built: strict "
             "types (no bool or string read as a number), finite numbers, the bounds below, and the checks each "
             "section's text states.", ""]
    for table, model in SECTIONS:
        title = table if table.startswith("[[") else (f"[{table}]" if table else "top level")
        if table in schema.UNIONS:  # a member of a tagged union: the table it is, told by its tag
            tag = schema.UNIONS[table][0]
            title += f'` with `{tag} = "{typing.get_args(model.model_fields[tag].annotation)[0]}"'
        lines += [f"## `{title}`", "", _doc(model), "", "| key | type | default | allowed | meaning |",
                  "|---|---|---|---|---|"]
        for name, field in model.model_fields.items():
            meaning = " ".join((field.description or "").replace("|", "/").split())  # one table row
            lines.append(f"| `{name}` | {_type(field.annotation)} | {_default(field)} | {_allowed(field)} | "
                         f"{meaning} |")
        lines.append("")
    return "\n".join(lines)


if __name__ == "__main__":
    print(markdown())
