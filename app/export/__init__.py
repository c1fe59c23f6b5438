"""Exports of a robot's derivation: a LaTeX document, Markdown, a Python module, C sources (pure: no FastAPI).

Everything is built from the derivation answers (the dicts of
:func:`app.symbolic.derivation.derive_kinematics` and ``derive_dynamics``, as
the API caches them), so the slow part, the derivation, is never repeated:

* ``tex``: :func:`app.export.latex.latex_document`;
* ``md``: :func:`app.export.markdown.markdown_document`;
* ``python``: :func:`app.export.source_code.python_module`;
* ``c``: :func:`app.export.source_code.c_sources` (a header and a source file);
* ``urdf``: :func:`app.export.urdf.urdf_document` (the robot itself, from its table: no derivation needed).

>>> from app.model import load_robot
>>> from app.symbolic.derivation import derive_kinematics
>>> robot = load_robot("planar-2r")
>>> export = export_derivation(robot, "python", derive_kinematics(robot), robot_id="planar-2r")
>>> list(export.files), export.media_type
(['planar_2r.py'], 'text/x-python')
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from app.model.robot import Robot

FORMATS = ("tex", "md", "python", "c", "urdf")
NEEDS_DERIVATION = {"tex", "md", "python", "c"}
MEDIA_TYPES = {"tex": "application/x-tex", "md": "text/markdown", "python": "text/x-python", "c": "application/json", "urdf": "application/xml"}


def robot_slug(text: str) -> str:
    """A robot id for file names and identifiers: ``"Planar 2R"`` → ``planar-2r``.

    >>> robot_slug("Stanford arm (Spong)"), robot_slug("  "), robot_slug("my_robot.v2")
    ('stanford-arm-spong', 'robot', 'my-robot-v2')
    """
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-")[:60].strip("-") or "robot"


@dataclass(frozen=True)
class Export:
    """One export: its files (name → text, in order) and the media type of the REST answer."""

    format: str
    files: dict[str, str]

    @property
    def media_type(self) -> str:
        return MEDIA_TYPES[self.format]

    @property
    def filename(self) -> str:
        """The one file's name; for C, the name of the JSON answer holding both files."""
        return next(iter(self.files)) if len(self.files) == 1 else next(iter(self.files)).rsplit(".", 1)[0] + "-c.json"

    def text(self) -> str:
        """The text (for C: both files, each after a separator comment naming it)."""
        if len(self.files) == 1:
            return next(iter(self.files.values()))
        return "\n".join(f"/* ==== {name} ==== */\n{text}" for name, text in self.files.items())


def export_derivation(robot: Robot, fmt: str, kinematics: dict | None, dynamics: dict | None = None, robot_id: str | None = None) -> Export:
    """Build the export ``fmt`` (one of FORMATS) of ``robot`` from its derivation answers (None for ``urdf``)."""
    from app.export.latex import latex_document
    from app.export.markdown import markdown_document
    from app.export.source_code import c_identifier, c_sources, python_module, results_from_answers
    from app.export.urdf import urdf_document

    if fmt not in FORMATS:
        raise ValueError(f"unknown export format {fmt!r}; formats: {', '.join(FORMATS)}")
    robot_id = robot_slug(robot_id or robot.name)
    if fmt == "urdf":
        return Export(fmt, {f"{robot_id}.urdf": urdf_document(robot, robot_id)})
    if fmt == "tex":
        return Export(fmt, {f"{robot_id}.tex": latex_document(robot, kinematics, dynamics, robot_id)})
    if fmt == "md":
        return Export(fmt, {f"{robot_id}.md": markdown_document(robot, kinematics, dynamics, robot_id)})
    results = results_from_answers(robot, kinematics, dynamics, robot_id)
    if fmt == "python":
        return Export(fmt, {f"{c_identifier(robot_id)}.py": python_module(results)})
    header, source = c_sources(results)
    return Export(fmt, {f"{robot_id}.h": header, f"{robot_id}.c": source})


def export_task(robot: Robot, fmt: str, kinematics: dict, dynamics: dict | None, robot_id: str | None) -> dict[str, str]:
    """In a derivation worker: the export's files.  Any failure comes back as a ValueError (a 422)."""
    try:
        return export_derivation(robot, fmt, kinematics, dynamics, robot_id).files
    except MemoryError:
        raise
    except Exception as error:  # noqa: BLE001 - reported to the client with this message
        raise ValueError(f"the {fmt} export failed: {type(error).__name__}: {error}") from None
