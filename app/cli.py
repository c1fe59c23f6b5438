"""The ``dhlab`` command (docs/contract.md, "CLI").

    dhlab serve [--host 127.0.0.1] [--port 8000]
    dhlab robots
    dhlab derive ROBOT [--dynamics] [--budget SECONDS] [--format text|latex|json]
    dhlab evaluate ROBOT --q 0.1,0.2 [--qd …] [--qdd …] [--format text|json]
    dhlab ik ROBOT --T r11,r12,…,r44 | --q 0.1,0.2 | --steps [--format text|json]
    dhlab check ROBOT TARGET ANSWER [--format text|json]
    dhlab export ROBOT --format tex|md|python|c [--output PATH] [--no-dynamics]
    dhlab convert ROBOT --to standard|modified [--format text|json|yaml]

Every error is one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence

from app.api.settings import SettingsError
from app.model.expressions import ExpressionError, parse_expression
from app.model.spec import SpecError, UnknownRobot, builtin_robot_ids, load_robot

VECTOR_OPTIONS = ("--q", "--qd", "--qdd", "--T")
TRUSTED_LENGTH = 1_000_000  # dhlab's own results, read back for printing


class UsageError(Exception):
    """A command-line mistake, reported in one line."""


def _join_negative_vectors(argv: list[str]) -> list[str]:
    """Let ``--q -0.5,1.2`` work like ``--q=-0.5,1.2`` (argparse would read -0.5,1.2 as an option)."""
    result = []
    i = 0
    while i < len(argv):
        following = argv[i + 1] if i + 1 < len(argv) else ""
        if argv[i] in VECTOR_OPTIONS and following[:1] == "-" and (following[1:2].isdigit() or following[1:2] == "."):
            result.append(f"{argv[i]}={argv[i + 1]}")
            i += 2
            continue
        result.append(argv[i])
        i += 1
    return result


def _answers_may_start_with_minus(argv: list[str]) -> list[str]:
    """`dhlab check planar-2r 'c[1,1,2]' '-m2*l1*lc2*s2'`: an answer is an expression, not an option."""
    if not argv or argv[0] != "check" or "--" in argv:
        return argv
    options, positionals, rest = [], [], iter(argv[1:])
    for token in rest:
        if token in ("-h", "--help") or token.startswith("--format="):
            options.append(token)
        elif token == "--format":
            options += [token, next(rest, "")]
        else:
            positionals.append(token)
    return ["check", *options, "--", *positionals]


def parse_vector(text: str | None, name: str) -> list[float] | None:
    """'0.1,-0.2,pi/2' → [0.1, -0.2, 1.5707…]; entries may be expressions without symbols."""
    if text is None:
        return None
    values = []
    for position, item in enumerate(text.split(","), start=1):
        try:
            expr = parse_expression(item.strip())
        except ExpressionError as error:
            raise UsageError(f"--{name}: entry {position} ({item.strip()!r}): {error}") from None
        if expr.free_symbols:
            raise UsageError(f"--{name}: entry {position} ({item.strip()!r}) must be a number")
        value = float(expr)
        if not math.isfinite(value):
            raise UsageError(f"--{name}: entry {position} must be finite")
        values.append(value)
    return values


class _ArgumentParser(argparse.ArgumentParser):
    """argparse, but a usage mistake is one line (UsageError) instead of a usage block."""

    def error(self, message: str) -> None:
        raise UsageError(f"{message} (see 'dhlab --help')")


def _parser() -> argparse.ArgumentParser:
    parser = _ArgumentParser(prog="dhlab", description="Derive and explore robot-arm kinematics and dynamics from DH tables.")
    commands = parser.add_subparsers(dest="command", required=True)

    serve = commands.add_parser("serve", help="run the web app")
    serve.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1; 0.0.0.0 for a classroom)")
    serve.add_argument("--port", type=int, default=8000)

    commands.add_parser("robots", help="list the built-in robots")

    derive = commands.add_parser("derive", help="derive kinematics (and dynamics) step by step")
    derive.add_argument("robot", help="built-in id or path to a YAML/JSON spec")
    derive.add_argument("--dynamics", action="store_true", help="also derive the Euler-Lagrange dynamics")
    derive.add_argument("--budget", type=_seconds, metavar="SECONDS",
                        help="at most this long per derivation: the parts after A_i, T, J (and D) that have not finished "
                             "by then are reported as unfinished (default: no limit)")
    derive.add_argument("--format", choices=["text", "latex", "json"], default="text")

    evaluate = commands.add_parser("evaluate", help="evaluate frames, Jacobian and dynamics at a configuration")
    evaluate.add_argument("robot", help="built-in id or path to a YAML/JSON spec")
    evaluate.add_argument("--q", required=True, help="joint values, comma-separated (radians / metres)")
    evaluate.add_argument("--qd", help="joint velocities, comma-separated (default 0)")
    evaluate.add_argument("--qdd", help="joint accelerations, comma-separated (default 0)")
    evaluate.add_argument("--format", choices=["text", "json"], default="text")
    ik = commands.add_parser("ik", help="every inverse-kinematics solution for a target pose (closed form where the arm has one)")
    ik.add_argument("robot", help="built-in id or path to a YAML/JSON spec")
    target = ik.add_mutually_exclusive_group()
    target.add_argument("--T", help="the target pose T0^n: 16 numbers row by row (or 12: the last row 0,0,0,1 left out), comma-separated")
    target.add_argument("--q", help="a configuration whose pose is the target, comma-separated")
    ik.add_argument("--steps", action="store_true", help="print the closed-form derivation as steps (LaTeX, the robot's symbols)")
    ik.add_argument("--format", choices=["text", "json"], default="text")
    check = commands.add_parser("check", help="check an answer against dhlab's derivation")
    check.add_argument("robot", help="built-in id or path to a YAML/JSON spec")
    check.add_argument("target", help="A3[2,4], T[1,1], T0_3[1,1], J[1,2], det, D[1,2], c[1,2,1], V, phi[1], tau[2]")
    check.add_argument("answer", help="your answer, e.g. 'a2*c1*c2 + a3*c1*c23'")
    check.add_argument("--format", choices=["text", "json"], default="text")

    export = commands.add_parser("export", help="the derivation as a LaTeX or Markdown document, or generated Python or C code")
    export.add_argument("robot", help="built-in id or path to a YAML/JSON spec")
    export.add_argument("--format", choices=["tex", "md", "python", "c", "urdf"], required=True)
    export.add_argument("--output", help="file to write (for c: a directory for ROBOT.h and ROBOT.c); default stdout")
    export.add_argument("--no-dynamics", action="store_true", help="kinematics only (dynamics are included when the robot has links)")

    urdf = commands.add_parser("import", help="a URDF file's serial chain as a DH table, with Spong's frame assignment step by step")
    urdf.add_argument("file", help="the URDF file (nothing it references is opened)")
    urdf.add_argument("--tip", help="the chain's last link (default: the end of the longest serial chain)")
    urdf.add_argument("--convention", choices=["standard", "modified"], default="standard")
    urdf.add_argument("--format", choices=["yaml", "json"], default="yaml")

    convert = commands.add_parser("convert", help="rewrite the robot in the other DH convention, with the proof that it is the same arm")
    convert.add_argument("robot", help="built-in id or path to a YAML/JSON spec")
    convert.add_argument("--to", choices=["standard", "modified"], required=True)
    convert.add_argument("--format", choices=["text", "json", "yaml"], default="text")
    return parser


def _format_table(rows: list[list[str]]) -> str:
    widths = [max(len(row[c]) for row in rows) for c in range(len(rows[0]))]
    return "\n".join("  " + "  ".join(cell.rjust(widths[c]) for c, cell in enumerate(row)) for row in rows)


def _shorthand(text: str, robot) -> str:
    """An entry of a result in textbook shorthand (c1, s23) and the robot's numbers; the plain entry if it is too
    long to re-parse."""
    from app.symbolic.notation import textbook_text

    try:
        return textbook_text(parse_expression(text, max_length=TRUSTED_LENGTH), robot.joint_variables, robot.numbers)
    except ExpressionError:
        return text


def _matrix_text(matrix: dict, robot) -> str:
    return _format_table([[_shorthand(e, robot) for e in row] for row in matrix["entries"]])


def _expression_text(expression: dict, robot) -> str:
    return _shorthand(expression["expr"], robot)


def _numbers_text(matrix: Sequence[Sequence[float]]) -> str:
    return _format_table([[f"{value: .6g}" for value in row] for row in matrix])


def command_robots() -> str:
    lines = []
    for robot_id in builtin_robot_ids():
        robot = load_robot(robot_id)
        lines.append(f"{robot_id:32} {robot.dof} DOF  {robot.convention:9} {robot.name}")
    return "\n".join(lines)


def _seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number of seconds: {text!r}") from None
    if not (0 < value < math.inf):
        raise argparse.ArgumentTypeError(f"the budget must be a positive number of seconds, not {text}")
    return value


def derive_within(kind: str, robot, budget: float | None) -> dict:
    """The staged answer of ``kind``; with a budget, each stage runs in a worker process that is ended when the
    budget is over (a stage in this process could not be stopped)."""
    from app.symbolic.derivation import derive_staged, run_stage

    if budget is None:
        return derive_staged(kind, robot)
    import multiprocessing

    from pebble import ProcessPool

    grace = 3.0  # a stage that stops itself at its deadline gets the time to say what it reached
    with ProcessPool(max_workers=1, context=multiprocessing.get_context("spawn")) as pool:
        def call(name, state, seconds):  # raises TimeoutError (concurrent.futures') when over
            timeout = None if seconds is None else seconds + grace
            return pool.schedule(run_stage, args=(kind, name, robot, state, seconds), timeout=timeout).result()

        return derive_staged(kind, robot, budget, call)


def command_derive(robot_source: str, dynamics: bool, output_format: str, budget: float | None = None) -> str:
    robot = load_robot(robot_source)
    if dynamics and not robot.has_dynamics:
        raise UsageError("this robot has no links (masses and inertias); --dynamics needs them")
    try:
        result = {"kinematics": derive_within("kinematics", robot, budget)}
        if dynamics:
            result["dynamics"] = derive_within("dynamics", robot, budget)
    except ValueError as error:
        raise UsageError(str(error)) from None
    if output_format == "json":
        return json.dumps(result, indent=2)
    if output_format == "latex":
        steps = result["kinematics"]["steps"] + (result["dynamics"]["steps"] if dynamics else [])
        return "\n\n".join(f"% {step['title']}\n\\[ {step['latex']} \\]" for step in steps)
    kin = result["kinematics"]
    out = [f"{robot.name} ({robot.convention} DH, {robot.dof} joints: {', '.join(kin['joint_variables'])})"]
    for i, A in enumerate(kin["A"], start=1):
        out += [f"\nA{i} =", _matrix_text(A, robot)]
    out += [f"\nT0^{robot.dof} =", _matrix_text(kin["T"], robot)]
    out += ["\nJ (base frame, [v; w]) =", _matrix_text(kin["jacobian"], robot)]
    singular = kin["singularity"]
    if singular["expression"]["expr"]:
        out += [f"\ndet = {_expression_text(singular['expression'], robot)}"]
        if singular["status"] == "complete" or singular["factors"]:
            out += ["factors: " + ", ".join(_expression_text(f, robot) for f in singular["factors"]) if singular["factors"] else "factors: none (never singular)"]
    for condition in singular["conditions"]:
        out.append(f"  - {condition['description']}")
    if dynamics:
        dyn = result["dynamics"]
        out += ["\nD(q) =", _matrix_text(dyn["D"], robot)]
        if dyn["christoffel"] is not None:
            out.append("\nChristoffel symbols (nonzero):" if dyn["christoffel"] else "\nAll Christoffel symbols are zero.")
            for c in dyn["christoffel"]:
                out.append(f"  c{c['i']}{c['j']}{c['k']} = {_expression_text(c, robot)}")
        if dyn["C"] is not None:
            out += ["\nC(q, qd) =", _matrix_text(dyn["C"], robot)]
        if dyn["V"] is not None:
            out.append(f"\nV = {_expression_text(dyn['V'], robot)}")
            for k, phi in enumerate(dyn["phi"], start=1):
                out.append(f"phi{k} = {_expression_text(phi, robot)}")
        for k, tau in enumerate(dyn["tau"] or [], start=1):
            out.append(f"tau{k} = {_expression_text(tau, robot)}")
    notes = [note for answer in result.values() for part in answer["parts"] for note in part["unfinished"]]
    if notes:
        out += ["\nNot finished:"] + [f"  - {note}" for note in notes]
    return "\n".join(out)


def command_evaluate(robot_source: str, q: list[float], qd, qdd, output_format: str) -> str:
    from app.numeric.evaluate import evaluate

    robot = load_robot(robot_source)
    try:
        result = evaluate(robot, q, qd, qdd)
    except ValueError as error:
        raise UsageError(str(error)) from None
    if output_format == "json":
        return json.dumps(result, indent=2)
    out = [f"{robot.name} at q = {q}", "\nT0^n =", _numbers_text(result["T"]), "\nJ =", _numbers_text(result["jacobian"])]
    out.append("\nsingular values: " + ", ".join(f"{s:.6g}" for s in result["singular_values"]))
    out.append(f"rank {result['rank']}, manipulability {result['manipulability']:.6g}, condition number {result['condition_number']:.6g}")
    out += [f"warning: {w}" for w in result["warnings"]]
    if "D" in result:
        out += ["\nD =", _numbers_text(result["D"]), "\nC =", _numbers_text(result["C"])]
        out.append("gravity: " + ", ".join(f"{g:.6g}" for g in result["gravity"]))
        out.append("tau: " + ", ".join(f"{t:.6g}" for t in result["tau"]))
    return "\n".join(out)


def command_ik(robot_source: str, T: list[float] | None, q: list[float] | None, output_format: str, steps: bool = False) -> str:
    from app.numeric.evaluate import compiled_robot
    from app.numeric.ik_closed import inverse_kinematics_answer

    robot = load_robot(robot_source)
    if T is None and q is None:
        if not steps:
            raise UsageError("give --T (the target pose), --q (a configuration whose pose is the target) or --steps")
        return _ik_steps_text(robot, output_format)
    if T is not None:
        if len(T) not in (12, 16):
            raise UsageError(f"--T needs 16 numbers (a 4 × 4 matrix row by row) or 12 (its first three rows), got {len(T)}")
        T = [T[0:4], T[4:8], T[8:12], T[12:16] if len(T) == 16 else [0.0, 0.0, 0.0, 1.0]]
    try:
        arm = compiled_robot(robot)
        answer = inverse_kinematics_answer(arm, T=T, q=q)
    except ValueError as error:
        raise UsageError(str(error)) from None
    singularity, unavailable = None, None
    if any(entry["status"] == "unavailable" for entry in answer["degenerate_sets"]) or (steps and answer["method"] == "closed-form"):
        singularity, unavailable = _singularity_of(robot)
    if answer["degenerate_sets"] and (singularity is not None or unavailable is not None):
        from app.numeric.ik_sets import sets_of

        sets = None if singularity is None else sets_of(robot, arm, singularity)
        answer = inverse_kinematics_answer(arm, T=T, q=q, sets=sets, unavailable=unavailable)
    if steps:
        from app.symbolic.ik_steps import inverse_kinematics_steps

        answer["steps"] = inverse_kinematics_steps(robot, singularity, unavailable)
    if output_format == "json":
        return json.dumps(answer, indent=2)
    count = len(answer["solutions"])
    out = [
        f"{robot.name}: {count} solution{'s' if count != 1 else ''} ({answer['method']}: {answer['structure']})",
        "target T0^n =",
        _numbers_text(answer["T"]),
    ]
    for entry in answer["degenerate_sets"]:
        out.append(f"degenerate: {entry['note']}")
        if entry["singular_sets"]:
            out += [f"  this is the {s['title']} {s['condition_latex']} of the kinematics derivation" for s in entry["singular_sets"]]
        elif entry["case"] != "unreachable":
            out.append(f"  (no singular set named: {entry['reason']})")
    for k, solution in enumerate(answer["solutions"], start=1):
        branch = ", ".join(f"{key} {value}" for key, value in solution["branch"].items())
        flags = "" if solution["within_limits"] else "  OUTSIDE the joint limits"
        near = solution["nearest"]
        if near is not None and near["merging"]:
            flags += f"  merging with {near['solution'] + 1} (max |Δq| {near['distance']:.2g}: a singular set is near)"
        numbers = ", ".join(f"{v:.6g}" for v in solution["q"])
        out.append(f"{k}. q = [{numbers}]  {branch + '  ' if branch else ''}residual {solution['residual']:.1e}{flags}")
    if steps:
        out += ["", _ik_steps_text(robot, "text", answer["steps"])]
    return "\n".join(out)


SETS_BUDGET = 20.0  # s: the singularity analysis that names the singular sets of a degenerate IK target stops by then


def _singularity_of(robot) -> tuple[dict | None, str | None]:
    """The ``singularity`` part of the robot's kinematics derivation (in this process, the analysis within SETS_BUDGET),
    or None and why not."""
    from app.symbolic.derivation import derive_staged

    try:
        return derive_staged("kinematics", robot, SETS_BUDGET)["singularity"], None
    except Exception as error:  # noqa: BLE001 - the solutions stand without it; the answer says why the sets are not named
        return None, f"the kinematics derivation failed: {error}"


def _ik_steps_text(robot, output_format: str, steps: list[dict] | None = None) -> str:
    from app.numeric.evaluate import compiled_robot
    from app.numeric.ik_closed import structure_of
    from app.symbolic.ik_steps import inverse_kinematics_steps

    if steps is None:
        steps = inverse_kinematics_steps(robot, *(_singularity_of(robot) if structure_of(compiled_robot(robot)) is not None else (None, None)))
    if output_format == "json":
        return json.dumps({"steps": steps}, indent=2)
    return "\n".join(f"{step['title']}:\n  {step['latex']}" for step in steps)


def command_check(robot_source: str, target: str, answer: str, output_format: str) -> str:
    from app.symbolic.checker import CheckError, check_answer

    robot = load_robot(robot_source)
    try:
        result = check_answer(robot, target, answer)
    except CheckError as error:
        raise UsageError(str(error)) from None
    if output_format == "json":
        return json.dumps(result, indent=2)
    if result["correct"]:
        return f"correct: {target} = {_expression_text(result['expected'], robot)}"
    lines = [
        f"not correct: {result['hint']}",
        f"  expected: {_expression_text(result['expected'], robot)}",
        f"  yours:    {_expression_text(result['answer'], robot)}",
    ]
    example = result["counterexample"]
    if example:
        at = ", ".join(f"{k} = {v:.4g}" for k, v in example["q"].items())
        lines.append(f"  at {at}: expected {example['expected']:.6g}, yours {example['answer']:.6g}")
    return "\n".join(lines)


def _robot_id(robot_source: str) -> str:
    """The built-in id, or the file name of a spec without its extension."""
    from pathlib import Path

    return robot_source if robot_source in builtin_robot_ids() else Path(robot_source).stem


def command_export(robot_source: str, output_format: str, output: str | None, dynamics: bool) -> str:
    from pathlib import Path

    from app.export import export_derivation
    from app.symbolic.derivation import derive_dynamics, derive_kinematics

    robot = load_robot(robot_source)
    needs_derivation = output_format != "urdf"
    kinematics = derive_kinematics(robot) if needs_derivation else None
    answers = derive_dynamics(robot) if needs_derivation and dynamics and robot.has_dynamics else None
    try:
        export = export_derivation(robot, output_format, kinematics, answers, _robot_id(robot_source))
    except ValueError as error:
        raise UsageError(str(error)) from None
    if output is None:
        return export.text()
    target = Path(output)
    if output_format == "c" or target.is_dir():
        target.mkdir(parents=True, exist_ok=True)
        paths = [target / name for name in export.files]
    else:
        paths = [target]
    for path, text in zip(paths, export.files.values()):
        path.write_text(text, encoding="utf-8")
    return "wrote " + ", ".join(str(path) for path in paths)


def command_convert(robot_source: str, to: str, output_format: str) -> str:
    from app.model.yaml_io import write_yaml
    from app.symbolic.conventions import (
        ConversionError,
        conversion_answer,
        convert_convention,
    )

    robot = load_robot(robot_source)
    try:
        if output_format == "json":
            return json.dumps(conversion_answer(robot, to), indent=2)
        conversion = convert_convention(robot, to)
    except ConversionError as error:
        raise UsageError(str(error)) from None
    fixed = [("tool", conversion.tool, "T0^n(original) = T0^n(converted) * T_tool"), ("base", conversion.base, "T0^n(original) = T_base * T0^n(converted)")]
    if output_format == "yaml":
        lines = [f"# {robot.name} in {to} DH, converted by dhlab from its {robot.convention} DH table."]
        for name, matrix, meaning in fixed:
            if matrix is not None:
                lines.append(f"# The spec has no {name} field: {meaning}, T_{name} =")
                lines += ["#   " + row for row in _matrix_text(_matrix_answer(matrix, robot), robot).splitlines()]
        lines.append(f"# Same T0^n: {'yes' if conversion.same_T else 'NO'} (numeric max error {conversion.numeric_error:.2g}).")
        return "\n".join(lines) + "\n" + write_yaml(conversion.spec).rstrip()
    out = [f"{robot.name}: {robot.convention} DH -> {to} DH", "", conversion.explanation]
    for title, table_robot in ((f"\n{robot.convention} DH table:", robot), (f"\n{to} DH table:", conversion.converted)):
        header = ["i", "a", "alpha", "d", "theta"] if table_robot.convention == "standard" else ["i", "a(i-1)", "alpha(i-1)", "d", "theta"]
        rows = [header] + [[str(j.index)] + [_shorthand(str(cell), robot) for cell in j.row.cells()] for j in table_robot.joints]
        out += [title, _format_table(rows)]
    for name, matrix, meaning in fixed:
        if matrix is not None:
            out += [f"\nfixed {name} transform ({meaning}):", _matrix_text(_matrix_answer(matrix, robot), robot)]
    if conversion.tool is None and conversion.base is None:
        out.append("\nno fixed tool or base transform is needed")
    out.append("\nframes (original frame k = base * converted frame k * G_k):")
    for k, G in enumerate(conversion.frame_transforms[1:], start=1):
        out.append(
            f"  frame {k}: "
            + ("the same" if G == G.eye(4) else "G_k = " + "; ".join(", ".join(_shorthand(str(G[r, c]), robot) for c in range(4)) for r in range(3)))
        )
    if robot.links is not None:
        out.append("links: com and inertia re-expressed in the new frames (see --format yaml or json)")
    proof = "proved symbolically" if conversion.symbolic_proof else "checked numerically only"
    out.append(f"\nsame T0^{robot.dof}: {'yes' if conversion.same_T else 'NO'} ({proof}; numeric max error {conversion.numeric_error:.2g})")
    return "\n".join(out)


def command_import(path: str, tip: str | None, convention: str, output_format: str) -> str:
    """``dhlab import``: json prints the POST /api/import/urdf answer; yaml the spec, base, tool and warnings as comments."""
    import yaml

    from app.model.urdf import MAX_URDF_BYTES
    from app.symbolic.frames import import_urdf

    with open(path, "rb") as handle:
        data = handle.read(MAX_URDF_BYTES + 1)
    answer = import_urdf(data.decode("utf-8", "replace"), tip, convention)
    if output_format == "json":
        return json.dumps(answer, indent=2)
    lines = [
        f"# {answer['robot']['name']}: {convention} DH table of the URDF chain to '{answer['tip']}', imported by dhlab.",
        "# DH rows drive the URDF joints " + ", ".join(answer["joints"]) + ".",
    ]
    for name in ("base", "tool"):
        if answer[name] is not None:
            lines.append(f"# T_URDF(q) = T_base * T0^n(q) * T_tool; T_{name} =")
            lines += ["#   " + "  ".join(f"{entry:>14}" for entry in row) for row in answer[name]["entries"]]
    lines.append(f"# Same pose as the URDF: {'yes' if answer['same_T'] else 'NO'} (max deviation {answer['max_deviation']:.2g}).")
    lines += [f"# note: {warning}" for warning in answer["warnings"]]
    return "\n".join(lines) + "\n" + yaml.safe_dump(answer["robot"], sort_keys=False, allow_unicode=True, width=120).rstrip()


def _matrix_answer(matrix, robot) -> dict:
    from app.symbolic.notation import expression_text

    return {"entries": [[expression_text(matrix[r, c], robot.numbers) for c in range(matrix.cols)] for r in range(matrix.rows)]}


def command_serve(host: str, port: int) -> None:
    import uvicorn

    from app.main import create_app

    print(f"dhlab: serving on http://{host}:{port}/ (Ctrl+C to stop)", flush=True)
    app = create_app()
    uvicorn.run(
        app,
        host=host,
        port=port,
        log_level="warning",
        ws_max_size=app.state.settings.max_body_bytes,
        # per-message deflate costs ~40 % of a room's fan-out CPU for small JSON messages
        ws_per_message_deflate=False,
    )


def main(argv: Sequence[str] | None = None) -> int:
    argv = _answers_may_start_with_minus(_join_negative_vectors(list(sys.argv[1:] if argv is None else argv)))
    parser = _parser()
    try:
        args = parser.parse_args(argv)
        if args.command == "serve":
            command_serve(args.host, args.port)
            return 0
        if args.command == "robots":
            output = command_robots()
        elif args.command == "derive":
            output = command_derive(args.robot, args.dynamics, args.format, args.budget)
        elif args.command == "ik":
            output = command_ik(args.robot, parse_vector(args.T, "T"), parse_vector(args.q, "q"), args.format, args.steps)
        elif args.command == "check":
            output = command_check(args.robot, args.target, args.answer, args.format)
        elif args.command == "export":
            output = command_export(args.robot, args.format, args.output, not args.no_dynamics)
        elif args.command == "import":
            output = command_import(args.file, args.tip, args.convention, args.format)
        elif args.command == "convert":
            output = command_convert(args.robot, args.to, args.format)
        else:
            q = parse_vector(args.q, "q")
            output = command_evaluate(args.robot, q, parse_vector(args.qd, "qd"), parse_vector(args.qdd, "qdd"), args.format)
    except (UsageError, UnknownRobot, SettingsError) as error:
        print(f"dhlab: {error}".replace("\n", " "), file=sys.stderr)
        return 2
    except SpecError as error:
        print(f"dhlab: invalid robot: {error}".replace("\n", " "), file=sys.stderr)
        return 2
    except OSError as error:
        print(f"dhlab: {error}".replace("\n", " "), file=sys.stderr)
        return 2
    try:
        print(output)
    except BrokenPipeError:  # `dhlab robots | head -1`
        sys.stderr.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
