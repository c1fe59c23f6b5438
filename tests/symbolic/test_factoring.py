"""Factoring that a bad random pick cannot stall: sympy's Wang factorisation restarted, and the interrupt it uses.

The 5R table below is the one a hypothesis run drew when a CI run stalled for over 30 minutes in
``dmp_zz_wang`` (sympy issue #20456): its 128-term minor factors in 0.2–0.4 s for most seeds of sympy's
generator and takes over 20 s for seeds 12 and 28 (measured with sympy 1.14).
"""

from __future__ import annotations

import time

import pytest
import sympy.core.random

from app.model import load_robot
from app.symbolic import simplify
from app.symbolic.simplify import OutOfTime, Overran, interrupt_after, restarted_factor_list
from app.symbolic.singularity import COMPLETE, jacobian_singularity

STALLED_5R = [("pi/3", "0.3", "0.4"), ("pi/4", "0.5", "0"), ("pi/6", "0.3", "0.2"), ("pi/4", "0.3", "0.2"), ("pi/2", "0", "0")]
BAD_SEED = 12  # a seed for which the minor's factorisation takes over 20 s


def stalled_robot():
    return load_robot({"name": "stalled", "convention": "standard", "joints": [
        {"type": "R", "q": f"q{i + 1}", "a": a, "alpha": alpha, "d": d, "theta": f"q{i + 1}"}
        for i, (alpha, a, d) in enumerate(STALLED_5R)]})


@pytest.fixture(scope="module")
def minor():
    """The 128-term minor of the 5R's Jacobian, as the singularity analysis asks for its factors."""
    asked = []
    original = simplify.restarted_factor_list

    def recording(poly, deadline=None):
        asked.append(poly)
        return original(poly, deadline)

    simplify.restarted_factor_list = recording
    try:
        jacobian_singularity(stalled_robot())
    finally:
        simplify.restarted_factor_list = original
    (poly,) = [p for p in asked if len(p.terms()) == 128]
    return poly


@pytest.fixture
def overruns(monkeypatch):
    """How many attempts were interrupted."""
    count = [0]
    original = simplify.interrupt_after

    class Counting:
        def __init__(self, seconds):
            self.inner = original(seconds)
            self.overran = self.inner.overran

        def __enter__(self):
            return self.inner.__enter__()

        def __exit__(self, *error):
            count[0] += error[0] is self.overran
            return self.inner.__exit__(*error)

    monkeypatch.setattr(simplify, "interrupt_after", Counting)
    return count


def test_a_busy_block_is_interrupted_through_a_broad_except_and_a_short_one_is_not():
    start = time.monotonic()
    with pytest.raises(Overran):
        with interrupt_after(0.05):
            while True:
                try:
                    sum(range(100))
                except Exception:  # noqa: BLE001, S112 - what a library's broad handler would do: Overran passes it
                    continue
    assert time.monotonic() - start < 5
    with interrupt_after(5):
        total = sum(range(1000))
    assert total == 499500


def test_without_a_thread_to_time_it_the_block_runs_to_its_end(monkeypatch):
    import threading

    def refuse(self):
        raise RuntimeError("can't start new thread")  # a worker process at its address-space limit

    monkeypatch.setattr(threading.Timer, "start", refuse)
    with interrupt_after(0.001):
        time.sleep(0.05)
        finished = True
    assert finished


def test_an_interrupt_caught_inside_the_block_is_raised_again():
    caught = 0
    with pytest.raises(Overran):
        with interrupt_after(0.02):
            while True:
                try:
                    while True:
                        pass
                except Overran:
                    caught += 1  # swallowed once: the next comes REFIRE later
                    if caught > 1:
                        raise
    assert caught == 2


def test_an_enclosing_time_limit_is_not_taken_for_an_attempts_own(minor, monkeypatch):
    """restarted_factor_list inside a block of 0.3 s, its first attempt (bad seed) allowed 5 s: the enclosing block's
    interrupt comes through as that block's, not as a reason to restart."""
    monkeypatch.setattr(simplify, "FACTOR_SEED", BAD_SEED)
    start = time.monotonic()
    outer = interrupt_after(0.3)
    with pytest.raises(Overran) as raised:
        with outer:
            restarted_factor_list(minor)
    assert isinstance(raised.value, outer.overran)
    assert time.monotonic() - start < 3


def test_an_interrupt_never_comes_out_after_its_block():
    """Blocks from 0 to 20 ms under a 5-ms timer (the timer thread also waits for the GIL, up to the 5-ms switch
    interval): the exception is raised inside the block or not at all, never in the busy loop after it."""
    interrupted = 0
    for k in range(150):
        try:
            with interrupt_after(0.005):
                end = time.perf_counter() + 0.02 * k / 150
                while time.perf_counter() < end:
                    pass
        except Overran:
            interrupted += 1
        after = time.perf_counter() + 0.006  # past the timer: a late exception would land here, and fail the test
        while time.perf_counter() < after:
            pass
    assert 0 < interrupted < 150  # both kinds of block happened


def test_a_bad_random_pick_is_restarted_with_the_next_seed(minor, overruns, monkeypatch):
    expected = minor.factor_list()  # whatever sympy's generator holds now: almost always a good pick
    state = sympy.core.random.rng.getstate()
    monkeypatch.setattr(simplify, "FACTOR_SEED", BAD_SEED)
    assert restarted_factor_list(minor) == expected
    assert overruns[0] == 1  # seed 12 ran out its attempt, seed 13 factored
    assert sympy.core.random.rng.getstate() == state  # the caller's generator is left as it was


def test_a_good_seed_factors_at_the_first_attempt(minor, overruns):
    constant, factors = restarted_factor_list(minor)
    assert overruns[0] == 0
    product = constant * minor.ring.one
    for factor, power in factors:
        product *= factor**power
    assert product == minor


def test_the_deadline_ends_the_restarts(minor, monkeypatch):
    monkeypatch.setattr(simplify, "FACTOR_SEED", BAD_SEED)
    start = time.monotonic()
    with pytest.raises(OutOfTime):
        restarted_factor_list(minor, deadline=start + 0.5)
    assert time.monotonic() - start < 10


def test_the_analysis_of_the_stalled_table_completes_from_a_bad_seed(monkeypatch):
    usual = jacobian_singularity(stalled_robot())
    monkeypatch.setattr(simplify, "FACTOR_SEED", BAD_SEED)
    result = jacobian_singularity(stalled_robot(), deadline=time.monotonic() + 60)
    assert result.status == COMPLETE == usual.status
    assert (result.factors, result.conditions) == (usual.factors, usual.conditions)
