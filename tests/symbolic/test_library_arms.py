"""The library's real arms against independent implementations (Robotics Toolbox, Pinocchio).

Each arm's published numbers are typed here again, from its source (the maker's
documentation or a paper, cited in its YAML file), into an oracle model that never
reads the app's files: :class:`tests.oracles.NumericDHRobot` for Robotics Toolbox and
Pinocchio, and for the Kinova Gen3 a Robotics Toolbox ``DHRobot`` with the user
guide's fixed base row as its base transform (the YAML folds that row into row 1).
Compared at random configurations within the limits:

* T0^n and the geometric Jacobian: the symbolic derivation (lambdified) and the
  numeric path, against RTB ``fkine``/``jacob0`` (and Pinocchio for the UR5e);
* D(q), g(q) and τ = D q̈ + C q̇ + g for the arms with inertial data (UR5e, UR20,
  Panda): the numeric path against Pinocchio's CRBA/RNEA and RTB's ``inertia``/``rne``,
  and the **symbolic** D and τ of the UR5e and UR20 against Pinocchio;
* the ABB IRB 120's zero pose against its product specification's drawing.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy

from app.model import load_robot
from app.numeric.numeric_robot import NumericRobot
from app.symbolic import dynamics as dyn
from app.symbolic.kinematics import chain_kinematics, geometric_jacobian
from tests.oracles import NumericDHRobot, pin_crba, pin_fk, pin_gravity, pin_jacobian, pin_rnea, rtb_fk, rtb_inertia, rtb_jacob0, rtb_rne

PI = math.pi
ZERO3 = [[0.0] * 3 for _ in range(3)]


def _tensor(ixx, ixy, ixz, iyy, iyz, izz):
    return [[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]


def _ur(d, a, mass, com, inertia):
    return NumericDHRobot(
        convention="standard", types=["R"] * 6, a=a, alpha=[PI / 2, 0, 0, PI / 2, -PI / 2, 0], d=d, theta=[0.0] * 6,
        mass=mass, com=com, inertia=inertia, gravity=[0.0, 0.0, -9.81])


# Universal Robots, "DH Parameters for calculations of kinematics and dynamics": UR5e (no tensors published)
UR5E = _ur(
    d=[0.1625, 0, 0, 0.1333, 0.0997, 0.0996], a=[0, -0.425, -0.3922, 0, 0, 0],
    mass=[3.761, 8.058, 2.846, 1.37, 1.3, 0.365],
    com=[[0, -0.02561, 0.00193], [0.2125, 0, 0.11336], [0.15, 0, 0.0265], [0, -0.0018, 0.01634], [0, 0.0018, 0.01634], [0, 0, -0.001159]],
    inertia=[ZERO3] * 6)
# the same page, UR20: masses, centres of mass and inertia matrices
UR20 = _ur(
    d=[0.2363, 0, 0, 0.2010, 0.1593, 0.1543], a=[0, -0.8620, -0.7287, 0, 0, 0],
    mass=[16.343, 29.632, 7.879, 3.054, 3.126, 0.846],
    com=[[0, -0.0610, 0.0062], [0.5226, 0, 0.2098], [0.3234, 0, 0.0604], [0, -0.0026, 0.0393], [0, 0.0024, 0.0379], [0, -0.0003, -0.0318]],
    inertia=[_tensor(0.0887, -0.0001, -0.0001, 0.0763, 0.0072, 0.0842), _tensor(0.1467, 0.0002, -0.0516, 4.6659, 0, 4.6348),
             _tensor(0.0261, -0.0001, -0.0290, 0.7576, 0, 0.7533), _tensor(0.0056, 0, 0, 0.0054, 0.0004, 0.0040),
             _tensor(0.0059, 0, 0, 0.0058, -0.0004, 0.0043), _tensor(0.0009, 0, 0, 0.0009, 0, 0.0012)])
# Franka's Craig-convention table; Gaz et al. 2019 (RA-L) inertial parameters [Ixx Ixy Ixz Iyy Iyz Izz]
PANDA = NumericDHRobot(
    convention="modified", types=["R"] * 7,
    a=[0, 0, 0, 0.0825, -0.0825, 0, 0.088], alpha=[0, -PI / 2, PI / 2, PI / 2, -PI / 2, PI / 2, PI / 2],
    d=[0.333, 0, 0.316, 0, 0.384, 0, 0], theta=[0.0] * 7,
    mass=[4.970684, 0.646926, 3.228604, 3.587895, 1.225946, 1.666555, 0.735522],
    com=[[3.875e-03, 2.081e-03, 0], [-3.141e-03, -2.872e-02, 3.495e-03], [2.7518e-02, 3.9252e-02, -6.6502e-02],
         [-5.317e-02, 1.04419e-01, 2.7454e-02], [-1.1953e-02, 4.1065e-02, -3.8437e-02], [6.0149e-02, -1.4117e-02, -1.0517e-02],
         [1.0517e-02, -4.252e-03, 6.1597e-02]],
    inertia=[_tensor(7.0337e-01, -1.3900e-04, 6.7720e-03, 7.0661e-01, 1.9169e-02, 9.1170e-03),
             _tensor(7.9620e-03, -3.9250e-03, 1.0254e-02, 2.8110e-02, 7.0400e-04, 2.5995e-02),
             _tensor(3.7242e-02, -4.7610e-03, -1.1396e-02, 3.6155e-02, -1.2805e-02, 1.0830e-02),
             _tensor(2.5853e-02, 7.7960e-03, -1.3320e-03, 1.9552e-02, 8.6410e-03, 2.8323e-02),
             _tensor(3.5549e-02, -2.1170e-03, -4.0370e-03, 2.9474e-02, 2.2900e-04, 8.6270e-03),
             _tensor(1.9640e-03, 1.0900e-04, -1.1580e-03, 4.3540e-03, 3.4100e-04, 5.4330e-03),
             _tensor(1.2516e-02, -4.2800e-04, -1.1960e-03, 1.0027e-02, -7.4100e-04, 4.8150e-03)],
    gravity=[0.0, 0.0, -9.81])
# KUKA's LBR iiwa 14 R820 specification: 360 / 420 / 400 / 126 mm, no offsets (kinematics only)
IIWA14 = NumericDHRobot(
    convention="standard", types=["R"] * 7, a=[0.0] * 7, alpha=[-PI / 2, PI / 2, PI / 2, -PI / 2, -PI / 2, PI / 2, 0],
    d=[0.36, 0, 0.42, 0, 0.4, 0, 0.126], theta=[0.0] * 7, mass=[0.0] * 7, com=[[0.0] * 3] * 7, inertia=[ZERO3] * 7)
# ABB's IRB 120 product specification: 290 / 270 / 70 / 302 / 72 mm; ABB's zero has the upper arm vertical
IRB120 = NumericDHRobot(
    convention="standard", types=["R"] * 6, a=[0, 0.27, 0.07, 0, 0, 0], alpha=[-PI / 2, 0, -PI / 2, PI / 2, -PI / 2, 0],
    d=[0.29, 0, 0, 0.302, 0, 0.072], theta=[0, -PI / 2, 0, 0, 0, 0], mass=[0.0] * 6, com=[[0.0] * 3] * 6, inertia=[ZERO3] * 6)

ORACLES = {"ur5e": UR5E, "ur20": UR20, "panda": PANDA, "kuka-iiwa14": IIWA14, "abb-irb120": IRB120}
WITH_DYNAMICS = ["ur5e", "ur20", "panda"]
CONFIGURATIONS = 4


def kinova_gen3_rtb():
    """The Kinova Gen3 user guide's classic DH table as printed: a fixed base row (α = π) and seven joints."""
    import roboticstoolbox as rtb
    from spatialmath import SE3

    d = [-(0.1564 + 0.1284), -(0.0054 + 0.0064), -(0.2104 + 0.2104), -(0.0064 + 0.0064), -(0.2084 + 0.1059), 0.0, -(0.1059 + 0.0615)]
    alpha = [PI / 2] * 6 + [PI]
    offset = [0.0] + [PI] * 6
    links = [rtb.RevoluteDH(d=d[i], a=0.0, alpha=alpha[i], offset=offset[i]) for i in range(7)]
    return rtb.DHRobot(links, base=SE3.Rx(PI), name="gen3")


def configurations(robot_id: str, count: int = CONFIGURATIONS) -> list[np.ndarray]:
    robot = load_robot(robot_id)
    rng = np.random.default_rng([sum(map(ord, robot_id)), 12])
    return [np.array([rng.uniform(*j.limits) for j in robot.joints]) for _ in range(count)]


def symbolic_kinematics(robot_id: str):
    """T0^n and J of the symbolic derivation, lambdified with the robot's parameter values."""
    robot = load_robot(robot_id)
    kinematics = chain_kinematics(robot)
    values = {sympy.Symbol(k, real=True): v for k, v in robot.parameters.items()}
    T = kinematics.frames[-1].xreplace(values)
    J = geometric_jacobian(robot, kinematics).xreplace(values)
    return sympy.lambdify(robot.joint_variables, T, "numpy"), sympy.lambdify(robot.joint_variables, J, "numpy")


@pytest.fixture(scope="module")
def symbolic():
    cache = {}

    def get(robot_id: str):
        if robot_id not in cache:
            cache[robot_id] = symbolic_kinematics(robot_id)
        return cache[robot_id]

    return get


@pytest.mark.parametrize("robot_id", sorted(ORACLES))
def test_forward_kinematics_and_jacobian_equal_robotics_toolbox(robot_id, symbolic):
    oracle = ORACLES[robot_id]
    T_of, J_of = symbolic(robot_id)
    numeric = NumericRobot.from_robot(load_robot(robot_id))
    for q in configurations(robot_id):
        expected_T, expected_J = rtb_fk(oracle, q), rtb_jacob0(oracle, q)
        np.testing.assert_allclose(np.array(T_of(*q), dtype=float), expected_T, atol=1e-12)
        np.testing.assert_allclose(np.array(J_of(*q), dtype=float), expected_J, atol=1e-12)
        frames, J = numeric.frames_and_jacobian(q)
        np.testing.assert_allclose(numeric.end_pose(q), expected_T, atol=1e-12)
        np.testing.assert_allclose(J, expected_J, atol=1e-12)


def test_ur5e_kinematics_equal_pinocchio(symbolic):
    T_of, J_of = symbolic("ur5e")
    for q in configurations("ur5e"):
        np.testing.assert_allclose(np.array(T_of(*q), dtype=float), pin_fk(UR5E, q), atol=1e-12)
        np.testing.assert_allclose(np.array(J_of(*q), dtype=float), pin_jacobian(UR5E, q), atol=1e-12)


def test_kinova_gen3_equals_the_user_guides_table_with_its_base_row(symbolic):
    gen3 = kinova_gen3_rtb()
    T_of, J_of = symbolic("kinova-gen3")
    numeric = NumericRobot.from_robot(load_robot("kinova-gen3"))
    for q in configurations("kinova-gen3"):
        expected_T, expected_J = gen3.fkine(q).A, gen3.jacob0(q)
        np.testing.assert_allclose(np.array(T_of(*q), dtype=float), expected_T, atol=1e-12)
        np.testing.assert_allclose(np.array(J_of(*q), dtype=float), expected_J, atol=1e-12)
        np.testing.assert_allclose(numeric.end_pose(q), expected_T, atol=1e-12)
        np.testing.assert_allclose(numeric.jacobian(q), expected_J, atol=1e-12)
    # at q = 0 the guide's arm stands straight up: the interface 1.1873 m above the base, offset 24.6 mm along -y
    np.testing.assert_allclose(numeric.end_pose(np.zeros(7))[:3, 3], [0.0, -0.0246, 1.1873], atol=1e-12)


def test_abb_irb120_zero_pose_is_the_product_specifications_drawing():
    pose = NumericRobot.from_robot(load_robot("abb-irb120")).end_pose(np.zeros(6))
    np.testing.assert_allclose(pose[:3, 3], [0.302 + 0.072, 0.0, 0.29 + 0.27 + 0.07], atol=1e-12)
    np.testing.assert_allclose(pose[:3, 2], [1.0, 0.0, 0.0], atol=1e-12)  # the flange faces forward


@pytest.mark.parametrize("robot_id", WITH_DYNAMICS)
def test_numeric_dynamics_equal_pinocchio_and_robotics_toolbox(robot_id):
    oracle = ORACLES[robot_id]
    numeric = NumericRobot.from_robot(load_robot(robot_id))
    rng = np.random.default_rng(7)
    for q in configurations(robot_id):
        qd, qdd = rng.uniform(-1, 1, numeric.n), rng.uniform(-1, 1, numeric.n)
        D = pin_crba(oracle, q)
        np.testing.assert_allclose(numeric.inertia_matrix(q), D, atol=1e-10)
        np.testing.assert_allclose(rtb_inertia(oracle, q), D, atol=1e-10)  # the two oracles agree
        np.testing.assert_allclose(numeric.gravity_vector(q), pin_gravity(oracle, q), atol=1e-9)
        tau = pin_rnea(oracle, q, qd, qdd)
        np.testing.assert_allclose(numeric.rnea(q, qd, qdd), tau, atol=1e-9)
        np.testing.assert_allclose(rtb_rne(oracle, q, qd, qdd), tau, atol=1e-9)


@pytest.mark.parametrize("robot_id", ["ur5e", "ur20"])
def test_symbolic_dynamics_equal_pinocchio(robot_id):
    """The symbolic D(q) and τ of a real six-axis arm (the UR20 with full inertia tensors) against CRBA and RNEA."""
    robot = load_robot(robot_id)
    oracle = ORACLES[robot_id]
    q_, qd_, qdd_ = robot.joint_variables, dyn.velocity_symbols(robot.joint_variables), dyn.acceleration_symbols(robot.joint_variables)
    values = {sympy.Symbol(k, real=True): v for k, v in robot.parameters.items()}
    D = dyn.inertia_matrix(robot)
    C = dyn.coriolis_matrix(dyn.christoffel_symbols(D, q_), qd_)
    phi = dyn.gravity_vector(dyn.potential_energy(robot), q_)
    tau = dyn.joint_torques(D, C, phi, qd_, qdd_)
    D_of = sympy.lambdify(q_, D.xreplace(values), "numpy")
    tau_of = sympy.lambdify(q_ + qd_ + qdd_, [t.xreplace(values) for t in tau], "numpy")
    rng = np.random.default_rng(11)
    for q in configurations(robot_id):
        qd, qdd = rng.uniform(-1, 1, 6), rng.uniform(-1, 1, 6)
        np.testing.assert_allclose(np.array(D_of(*q), dtype=float), pin_crba(oracle, q), atol=1e-10)
        np.testing.assert_allclose(np.array(tau_of(*q, *qd, *qdd), dtype=float), pin_rnea(oracle, q, qd, qdd), atol=1e-9)
    assert all(not isinstance(a, sympy.Float) for a in D.atoms(sympy.Number))  # exact: the published decimals as rationals
