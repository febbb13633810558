"""The walk figure shows what its titles say: the snapshot count it draws, and the feet's
contacts as the backend knows them (measured on dart, commanded on planar), tested on the
footfall data behind the figure."""

import numpy as np
import pytest

from helpers import ROOT
from mmb_lite import load
from mmb_lite.control.gaits import template
from mmb_lite.viz import walk

EXP1 = ROOT / "scenarios" / "paper_exp1.toml"


def tripods():
    phase = template("tripod")
    return np.flatnonzero(phase == 0.0), np.flatnonzero(phase == 0.5)


def alone_on_the_ground(stance):
    """Per tick, which tripod alone has every foot down (0 or 1), or -1; runs collapsed."""
    a, b = tripods()
    down_a, down_b = stance[:, a].all(axis=1), stance[:, b].all(axis=1)
    up_a, up_b = ~stance[:, a].any(axis=1), ~stance[:, b].any(axis=1)
    who = np.where(down_a & up_b, 0, np.where(down_b & up_a, 1, -1))
    who = who[who >= 0]
    return who[np.r_[True, who[1:] != who[:-1]]] if len(who) else who


def assert_tripods_alternate(stance, fraction_range, agree=1.0):
    a, b = tripods()
    for group in (a, b):                 # the legs of one tripod touch down together
        same = (stance[:, group] == stance[:, group[:1]]).all(axis=1).mean()
        assert same >= agree, (group, same)
    assert not (~stance).all(axis=1).any()          # never all six feet in the air
    seq = alone_on_the_ground(stance)
    assert len(seq) >= 5                            # several steps of each tripod...
    assert np.all(seq[1:] != seq[:-1])              # ...taking turns (collapsed runs alternate)
    lo, hi = fraction_range
    frac = walk.contact_fractions(stance)
    assert np.all((lo <= frac) & (frac <= hi)), frac


def test_planar_footfall_is_the_commanded_tripod_and_the_figure_says_so(tmp_path):
    rec = walk.record_walk(load(EXP1), "planar", seconds=3.0)
    assert rec["contacts"] == "commanded"
    assert np.array_equal(rec["stance"], rec["commanded"])     # planar pins exactly the commanded feet
    assert_tripods_alternate(rec["stance"], (0.5, 0.7))
    fig = walk.draw_walk(rec)
    snap, foot = fig.axes[0], fig.axes[1]
    assert snap.get_title().startswith("planar: 9 snapshots")
    # the torso outline is the 5-point closed line: one per snapshot drawn
    torsos = [ln for ln in snap.get_lines() if len(ln.get_xdata()) == 5]
    assert len(torsos) == 9
    assert "commanded stance" in foot.get_title()
    fig = walk.draw_walk(rec, snapshots=4)
    assert fig.axes[0].get_title().startswith("planar: 4 snapshots")
    assert walk.walk_figure(rec, tmp_path / "w.png").stat().st_size > 0


def test_dart_footfall_is_measured_and_shows_the_tripods_alternating():
    pytest.importorskip("dartpy")
    rec = walk.record_walk(load(EXP1), "dart", seconds=3.0, steer=0.1, every=2)
    assert rec["contacts"] == "measured"
    stance, cmd = rec["stance"], rec["commanded"]
    assert not np.array_equal(stance, cmd)          # measured, not a copy of the command
    assert (stance == cmd).mean() > 0.9             # but the feet mostly do what they are told
    # after the first step from rest (the robot settles), the tripods alternate
    settled = stance[rec["t"] > 0.4]
    assert_tripods_alternate(settled, (0.45, 0.7), agree=0.9)
    fig = walk.draw_walk(rec)
    assert fig.axes[0].get_title().startswith("dart: 5 snapshots")
    assert "measured" in fig.axes[1].get_title()
