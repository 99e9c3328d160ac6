"""Shared pydantic base: frozen, no unknown keys, no NaN or infinity, and no silent
conversion of booleans or text into numbers (pydantic's lax mode would read
``dt = true`` as 1.0 and ``K = "5"`` as 5.0)."""

from __future__ import annotations

import types
import typing

from pydantic import BaseModel, ConfigDict, model_validator


def _numbers_only(value, annotation, path: str) -> None:
    origin = typing.get_origin(annotation)
    if origin in (typing.Union, types.UnionType):
        if value is None:
            return
        numeric = [a for a in typing.get_args(annotation) if a is not type(None)]
        if len(numeric) == 1:
            _numbers_only(value, numeric[0], path)
        return
    if origin is typing.Annotated:
        _numbers_only(value, typing.get_args(annotation)[0], path)
        return
    if origin is list and isinstance(value, list):
        (item,) = typing.get_args(annotation) or (typing.Any,)
        for i, v in enumerate(value):
            _numbers_only(v, item, f"{path}[{i}]")
        return
    if annotation in (float, int) and isinstance(value, (bool, str)):
        kind = "a boolean" if isinstance(value, bool) else "text"
        raise ValueError(f"field '{path}' expects a number, got {kind} {value!r}")


class Config(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False,
                              validate_default=True)

    @model_validator(mode="before")
    @classmethod
    def _no_bool_or_text_for_numbers(cls, data):
        if isinstance(data, dict):
            for name, value in data.items():
                field = cls.model_fields.get(name)
                if field is not None:
                    _numbers_only(value, field.annotation, name)
        return data
