"""The page session's ``ik_solutions`` message over /ws/session (docs/api.md, "The page's session websocket").

Oracle: the planar 2R's two solutions in closed form, the other elbow of (q1, q2) being
(q1 + 2 atan2(l2 s2, l1 + l2 c2), −q2) (the robot file's l1, l2).
"""

from __future__ import annotations

import math

import pytest

from app.model import load_robot

from .test_api_session import (  # noqa: F401 (client: the fixture)
    assert_alive,
    assert_problem,
    client,
    hello,
    receive_until,
    reply_to,
    send,
    set_robot,
    state,
)

Q = [0.3, 1.2]


def test_ik_solutions_are_the_planar_2r_two_elbows_and_can_be_hidden(client):  # noqa: F811
    parameters = load_robot("planar-2r").parameters
    l1, l2 = float(parameters["l1"]), float(parameters["l2"])
    other = [Q[0] + 2 * math.atan2(l2 * math.sin(Q[1]), l1 + l2 * math.cos(Q[1])), -Q[1]]
    with client.websocket_connect("/ws/session") as ws:
        hello(ws)
        set_robot(ws, "planar-2r")
        state(ws, Q)
        send(ws, {"type": "ik_solutions", "show": True})
        reply = reply_to(ws)
        assert reply["type"] == "ik_solutions" and reply["shown"] is True and reply["target"] == "q"
        assert reply["method"] == "closed-form" and reply["degenerate"] == []
        solutions = [s["q"] for s in reply["solutions"]]
        assert len(solutions) == 2
        assert solutions[reply["current"]] == pytest.approx(Q, abs=1e-9)
        assert solutions[1 - reply["current"]] == pytest.approx([math.remainder(other[0], 2 * math.pi), other[1]], abs=1e-9)
        send(ws, {"type": "ik_solutions", "show": False})
        assert reply_to(ws) == {"type": "ik_solutions", "shown": False}
        assert_alive(ws)


def test_ik_solutions_before_a_robot_and_a_bad_show_are_problems(client):  # noqa: F811
    with client.websocket_connect("/ws/session") as ws:
        hello(ws)
        send(ws, {"type": "ik_solutions", "show": True})
        assert_problem(reply_to(ws), 409, ["type"])
        set_robot(ws, "planar-2r")
        send(ws, {"type": "ik_solutions", "show": "yes"})
        assert_problem(reply_to(ws), 422, ["show"])
        assert_alive(ws)


def test_a_stretched_planar_2r_names_the_elbow_singularity_the_banner_names(client):  # noqa: F811
    # q2 = 0: the two elbows are one solution, and its degenerate case is the banner's singular set, once the
    # kinematics derivation has arrived (before that the case says it is not known yet, then a refresh names it)
    with client.websocket_connect("/ws/session") as ws:
        hello(ws)
        set_robot(ws, "planar-2r")
        state(ws, [0.3, 0.0])
        send(ws, {"type": "ik_solutions", "show": True})
        reply = reply_to(ws)
        assert reply["type"] == "ik_solutions" and len(reply["solutions"]) == 1 and len(reply["degenerate_sets"]) == 1
        if reply["degenerate_sets"][0]["status"] == "unavailable":
            assert "not arrived" in reply["degenerate_sets"][0]["reason"]
            reply = receive_until(ws, lambda m: m["type"] == "ik_solutions" and m.get("refresh"))[-1]
        entry = reply["degenerate_sets"][0]
        assert entry["case"] == "elbow" and entry["status"] == "named" and entry["solutions"] == [0]
        assert [s["title"] for s in entry["singular_sets"]] == ["elbow singularity"]
        assert entry["singular_sets"][0]["condition_latex"].startswith("s_{2} = 0")
        banner = state(ws, [0.3, 0.0], seq=2)["singularity"]  # the banner at the same configuration, sets known now
        assert banner["title"] == "elbow singularity" and banner["condition_latex"] == entry["singular_sets"][0]["condition_latex"]
        assert_alive(ws)
