"""Helpers for the export tests: random robot specs, importing generated Python, compiling generated C.

The numbers the generated code gives are compared with ``app.numeric``
(:class:`~app.numeric.numeric_robot.NumericRobot`), an implementation that does not
use the symbolic results at all.
"""

from __future__ import annotations

import ctypes
import importlib.util
import math
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np

RTOL = 1e-9


def random_spec(seed: int, n: int = 3, convention: str = "standard", twists: str = "quarter", offsets: bool = False,
                full_inertia: bool = False) -> dict:
    """A random robot with links: R and P joints, symbolic lengths and masses, numeric centres of mass and inertias.

    ``twists``: "quarter" (multiples of π/2, written pi/2) or "float" (any angle, as a decimal).  ``offsets``
    adds constant angle offsets to θ, ``full_inertia`` off-diagonal inertia terms: both make the symbolic
    dynamics much slower (a 3-joint arm with both takes 30 s or more for D alone).
    """
    rng = np.random.default_rng(seed)
    joints, links, parameters = [], [], {}
    for i in range(1, n + 1):
        kind = "R" if rng.random() < 0.65 or i == 1 else "P"
        alpha = ["0", "pi/2", "-pi/2", "pi"][rng.integers(4)] if twists == "quarter" else repr(round(float(rng.uniform(-3, 3)), 3))
        parameters[f"a{i}"] = round(float(rng.uniform(0.1, 0.8)), 3)
        parameters[f"m{i}"] = round(float(rng.uniform(0.5, 3.0)), 3)
        offset = repr(round(float(rng.uniform(-1, 1)), 3)) if offsets else "0"
        joint = {"type": kind, "q": f"q{i}", "a": f"a{i}", "alpha": alpha, "limits": [-2.5, 2.5] if kind == "R" else [0.0, 0.5]}
        if kind == "R":
            joint.update(d=repr(round(float(rng.uniform(-0.3, 0.3)), 3)), theta=f"q{i} + {offset}")
        else:
            joint.update(d=f"q{i} + 0.2", theta=offset)
        joints.append(joint)
        A = rng.uniform(-0.05, 0.05, (3, 3))
        inertia = (A @ A.T if full_inertia else np.zeros((3, 3))) + np.diag(rng.uniform(0.01, 0.1, 3))
        links.append({
            "mass": f"m{i}",
            "com": [repr(round(float(c), 3)) for c in rng.uniform(-0.3, 0.3, 3)],
            "inertia": [[repr(round(float(inertia[r, c]), 4)) for c in range(3)] for r in range(3)],
        })
    for link in links:  # symmetric after rounding
        I = link["inertia"]
        for r in range(3):
            for c in range(r):
                I[r][c] = I[c][r]
    gravity = [repr(round(float(g), 3)) for g in rng.normal(size=3)]
    return {"name": f"random {seed}", "convention": convention, "joints": joints, "parameters": parameters,
            "links": links, "gravity": gravity}


def random_states(robot, count: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    lows = np.array([j.limits[0] for j in robot.joints])
    highs = np.array([j.limits[1] for j in robot.joints])
    for _ in range(count):
        yield rng.uniform(lows, highs), rng.uniform(-2, 2, robot.dof), rng.uniform(-2, 2, robot.dof)


def assert_close(actual, expected, what: str = "") -> None:
    """Equal to RTOL relative to the size of the expected values (1 where they are smaller)."""
    actual, expected = np.asarray(actual, float), np.asarray(expected, float)
    assert actual.shape == expected.shape, (what, actual.shape, expected.shape)
    scale = max(1.0, float(np.max(np.abs(expected)))) if expected.size else 1.0
    assert np.allclose(actual, expected, rtol=RTOL, atol=RTOL * scale), (what, np.max(np.abs(actual - expected)))


def import_module(path: Path):
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


class CLibrary:
    """Generated C compiled with ``gcc -O2 -shared -fPIC`` and called through ctypes."""

    def __init__(self, directory: Path, files: dict[str, str], dof: int):
        for name, text in files.items():
            (directory / name).write_text(text)
        header_name, source_name = list(files)
        library = directory / (Path(source_name).stem + ".so")
        result = subprocess.run(
            ["gcc", "-O2", "-shared", "-fPIC", "-std=c99", "-Wall", "-Wextra", "-Werror", "-o", str(library), str(directory / source_name), "-lm"],
            capture_output=True, text=True, timeout=120,
        )
        assert result.returncode == 0, result.stderr[-3000:]
        header = files[header_name]
        self.prefix = re.search(r"^void (dhlab_\w+?)_jacobian\(", header, re.M).group(1)
        fields = re.search(r"typedef struct \{(.*?)\} " + self.prefix + "_params;", header, re.S).group(1)
        self.fields = re.findall(r"double (\w+);", fields)
        self.Params = type("Params", (ctypes.Structure,), {"_fields_": [(name, ctypes.c_double) for name in self.fields]})
        self.lib = ctypes.CDLL(str(library))
        self.n = dof
        self.header = header

    def defaults(self):
        """A copy of the library's default parameter struct (the original is const: read-only memory)."""
        return self.Params.from_buffer_copy(self.Params.in_dll(self.lib, f"{self.prefix}_default_params"))

    def has(self, name: str) -> bool:
        return f"{self.prefix}_{name}(" in self.header

    def call(self, name: str, size: int, *vectors, params=None) -> np.ndarray:
        arrays = [(ctypes.c_double * self.n)(*map(float, v)) for v in vectors]
        out = (ctypes.c_double * size)()
        pointer = ctypes.byref(params) if params is not None else None
        getattr(self.lib, f"{self.prefix}_{name}")(*arrays, pointer, out)
        return np.array(out[:], dtype=float)


def have_gcc() -> bool:
    return shutil.which("gcc") is not None


def finite(values) -> bool:
    return all(math.isfinite(v) for v in np.ravel(values))
