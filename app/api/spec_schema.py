"""The JSON Schema of the ``robot`` field (a built-in id or a robot spec), as published in /openapi.json.

The service validates a spec itself (``app.model.spec``: located, textbook-worded
problems), so this schema only describes it; it states every rule JSON Schema can
state (keys, types, lengths, names, enums) so that generated clients and fuzzers
send well-formed specs.  What it cannot state is content: a cell must parse in the
expression language (``format: dh-expression``), θ of an R joint (d of a P joint)
must contain its joint variable, joint variables are distinct, ``links`` has one
entry per joint, limits are ordered, an inertia tensor is symmetric.  Those
answer 422 with the problem type :data:`app.api.problems.CONTENT_PROBLEM`.

>>> ROBOT_SPEC_SCHEMA["properties"]["joints"]["minItems"]
1
"""

from __future__ import annotations

from typing import Any

from app.model.expressions import MAX_CELL_LENGTH
from app.model.spec import MAX_BODIES, MAX_CHAIN_ROWS, MAX_JOINTS, MAX_LIMIT, MAX_PARAMETERS

NAME = r"^[A-Za-z][A-Za-z0-9_]*$"
CELL: dict[str, Any] = {
    "anyOf": [
        {"type": "string", "format": "dh-expression", "minLength": 1, "maxLength": MAX_CELL_LENGTH},
        {"type": "number"},
    ],
    "description": "an expression: numbers, + - * / ** ^, parentheses, names, pi, sin cos tan asin acos atan atan2 sqrt Abs",
}
ROW_CELL = {
    "anyOf": [*CELL["anyOf"], {"type": "null"}],
    "description": CELL["description"] + "; null or absent: 0 (θ of an R joint, d of a P joint: the joint variable)",
}
VECTOR = {"type": "array", "items": CELL, "minItems": 3, "maxItems": 3}
INERTIA = {"type": "array", "items": VECTOR, "minItems": 3, "maxItems": 3, "description": "3×3, symmetric, about the centre of mass"}
ROW_CELLS = {key: ROW_CELL for key in ("a", "alpha", "d", "theta")}
INERTIAL = {"mass": CELL, "com": VECTOR, "inertia": INERTIA}
LIMIT = {"type": "number", "minimum": -MAX_LIMIT, "maximum": MAX_LIMIT}

JOINT = {
    "type": "object",
    "additionalProperties": False,
    "properties": {
        "type": {"enum": ["R", "P"], "description": "revolute or prismatic (default R)"},
        "q": {"type": "string", "pattern": NAME, "description": "the joint variable's name (default q{i}, 1-based)"},
        **ROW_CELLS,
        "limits": {
            "anyOf": [{"type": "array", "items": LIMIT, "minItems": 2, "maxItems": 2}, {"type": "null"}],
            "description": "[lower, upper], lower < upper; null or absent: ±π for R, [0, 1] for P",
        },
    },
}
LINK = {"type": "object", "additionalProperties": False, "required": ["mass"], "properties": INERTIAL}
BODY = {
    "type": "object",
    "additionalProperties": False,
    "required": ["mass"],
    "properties": {
        "name": {"type": "string", "maxLength": 100},
        "frame": {"type": "integer", "minimum": 0, "maximum": MAX_JOINTS, "description": "0 (the base) to n"},
        "chain": {"type": "array", "maxItems": MAX_CHAIN_ROWS, "items": {"type": "object", "additionalProperties": False, "properties": ROW_CELLS}},
        **INERTIAL,
    },
}
ROBOT_SPEC_SCHEMA: dict[str, Any] = {
    "type": "object",
    "title": "RobotSpec",
    "description": "a robot spec (docs/contract.md, 'Robot spec')",
    "additionalProperties": False,
    "required": ["joints"],
    "properties": {
        "id": {"type": "string", "maxLength": 2000},
        "name": {"type": "string", "maxLength": 2000},
        "description": {"type": "string", "maxLength": 2000},
        "convention": {"enum": ["standard", "modified"]},
        "joints": {"type": "array", "items": JOINT, "minItems": 1, "maxItems": MAX_JOINTS},
        "parameters": {
            "type": ["object", "null"],
            "maxProperties": MAX_PARAMETERS,
            "propertyNames": {"pattern": NAME},
            "additionalProperties": {"type": "number"},
        },
        "links": {"type": ["array", "null"], "items": LINK, "minItems": 1, "maxItems": MAX_JOINTS, "description": "one per joint; null or absent: no dynamics"},
        "bodies": {"type": ["array", "null"], "items": BODY, "maxItems": MAX_BODIES},
        "gravity": VECTOR,
        "home": {
            "type": ["array", "null"],
            "items": {"type": "number"},
            "minItems": 1,
            "maxItems": MAX_JOINTS,
            "description": "the configuration shown first: one number per joint, inside its limits; null or absent: chosen by dhlab",
        },
    },
}
ROBOT_ID_SCHEMA = {"type": "string", "minLength": 1, "maxLength": 200, "description": "a built-in robot id (GET /api/robots)"}
ROBOT_SPEC_REF = {"$ref": "#/components/schemas/RobotSpec"}
ROBOT_INPUT_SCHEMA: dict[str, Any] = {"anyOf": [ROBOT_ID_SCHEMA, ROBOT_SPEC_REF]}


def publish_spec_schema(app) -> None:
    """Put RobotSpec into the app's OpenAPI components, where every ``robot`` field refers to it (one model in a
    generated client, not one per request)."""
    build = app.openapi

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is None:
            build().setdefault("components", {}).setdefault("schemas", {})["RobotSpec"] = ROBOT_SPEC_SCHEMA
        return app.openapi_schema

    app.openapi = openapi
