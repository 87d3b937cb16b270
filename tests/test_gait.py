"""Gait tools: loaders (OpenSim, CSV, malformed files), events, normalisation, periodic spline, cycle."""

from pathlib import Path

import numpy as np
import pytest

from leg_testbench.errors import BadInput
from leg_testbench.gait import (builtin_cycle, detect_events, first_cycle, fit_periodic, load_cycle, load_table,
                                normalise, shank_force)

DATA = Path(__file__).resolve().parent / "data"  # copies of ../shared/data (tests/data/README.md)
IK = DATA / "opensim_subject01" / "subject01_walk_IK.mot"
GRF = DATA / "opensim_subject01" / "subject01_walk1_grf.mot"
WINTER = DATA / "winter1987" / "winter_1987_natural_cadence_table_3_32.csv"


def test_opensim_loader_reads_header_and_columns():
    ik = load_table(IK)
    assert ik.in_degrees is True
    assert ik.time.size == 151 and ik.time[1] == pytest.approx(1 / 60, abs=1e-6)
    assert ik.column("pelvis_ty")[0] == pytest.approx(1.01790250)
    assert ik.column("knee_angle_r")[0] == pytest.approx(-5.12860733)


def test_csv_loader_on_winter_table():
    winter = load_table(WINTER)  # first column (percent_stride) is the abscissa
    assert winter.time[-1] == 100 and winter.time.size == 51
    assert winter.column("hip_mean_deg")[0] == pytest.approx(19.33)
    assert winter.column("knee_mean_deg")[25] == pytest.approx(13.86)


def test_heel_strikes_and_toe_off_from_grf():
    grf = load_table(GRF)
    events = detect_events(grf.time, grf.column("ground_force_vy"))
    # data/README.md: right heel strikes at about 0.618 s and 1.853 s
    assert events.heel_strikes[:2] == pytest.approx([0.618, 1.853], abs=0.003)
    hs, to, hs2 = first_cycle(grf.time, grf.column("ground_force_vy"))
    assert 0.55 < (to - hs) / (hs2 - hs) < 0.7  # stance about 60-65 % of the cycle


def test_stances_pair_heel_strikes_with_their_toe_offs():
    t = np.arange(0.0, 3.0, 0.001)
    fz = np.zeros_like(t)
    for a, b in ((0.2, 0.9), (1.4, 2.1), (2.6, 3.1)):  # the last stance runs past the end
        fz[(t >= a) & (t < b)] = 300.0
    fz[(t >= 0.23) & (t < 0.25)] = 0.0  # a 20 ms heel bounce: not a new stance
    stances = detect_events(t, fz, 20.0).stances()
    assert np.allclose(stances, [(0.2, 0.9), (1.4, 2.1)], atol=1.5e-3)


def test_events_need_a_full_cycle():
    t = np.linspace(0, 1, 101)
    fz = np.where((t > 0.2) & (t < 0.8), 700.0, 0.0)  # one contact only
    with pytest.raises(BadInput, match="no full gait cycle"):
        first_cycle(t, fz)


def test_normalise_maps_cycle_ends():
    t = np.linspace(0.0, 2.0, 201)
    pct, x = normalise(t, t**2, 0.5, 1.5, n=101)
    assert pct[[0, 50, 100]] == pytest.approx([0, 50, 100])
    assert x[[0, 50, 100]] == pytest.approx([0.25, 1.0, 2.25], abs=1e-3)


@pytest.mark.parametrize("text, match", [
    ("1,2,3\n4,5,6\n", "header"),
    ("time,a\n0,1\n1\n", "has 1 values"),
    ("time,a\n0,1\n1,x\n", "'x' is not a number"),
    ("time,a\n0,1\n0,2\n", "increase strictly"),
    ("time,a,a\n0,1,2\n1,2,3\n", "duplicate"),
])
def test_malformed_csv_is_bad_input(tmp_path, text, match):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(BadInput, match=match):
        load_table(path)


def test_mot_without_endheader_is_bad_input(tmp_path):
    path = tmp_path / "bad.mot"
    path.write_text("version=1\ntime\tpelvis_ty\n0\t1\n")
    with pytest.raises(BadInput, match="endheader"):
        load_table(path)


def test_grf_file_without_full_cycle_is_bad_input(tmp_path):
    lines = GRF.read_text().splitlines()
    end = next(i for i, line in enumerate(lines) if line.strip() == "endheader")
    body = lines[end + 2:]
    cut = [row for row in body if float(row.split()[0]) < 1.5]  # only one right heel strike
    path = tmp_path / "short_grf.mot"
    path.write_text("\n".join(lines[:end + 2] + cut) + "\n")
    with pytest.raises(BadInput, match="no full gait cycle"):
        load_cycle(IK, path)


def _stride():
    """One stride of pelvis height from the built-in file: the recording does not close on itself."""
    ik = load_table(Path(__file__).resolve().parents[1] / "leg_testbench" / "data" / "normal_walking_ik.mot")
    cycle = builtin_cycle()
    hs = 0.6183  # first right heel strike in that file (within a GRF sample)
    keep = (ik.time >= hs) & (ik.time < hs + cycle.period)
    return ik.time[keep] - hs, ik.column("pelvis_ty")[keep], cycle.period


def test_periodic_spline_is_c2_at_the_wrap_where_the_data_jumps():
    t, y, period = _stride()
    dt = t[1] - t[0]
    # raw data repeated: the slope across the wrap differs from the slope just before it
    wrap_slope = (y[0] - y[-1]) / (t[0] + period - t[-1])
    before = (y[-1] - y[-2]) / dt
    raw_jump = abs(wrap_slope - before)
    assert raw_jump > 0.05  # m/s: the stride ends 3 mm below where it starts
    for knots in (None, 30):
        s = fit_periodic(t, y, period=period, knots=knots)
        eps = 1e-7
        for nu in (0, 1, 2):
            left, right = s(t[0] + period - eps, nu), s(t[0] + eps, nu)
            scale = np.max(np.abs(s(np.linspace(0, period, 500), nu)))
            assert abs(left - right) < 1e-4 * scale
    exact = fit_periodic(t, y, period=period)  # the seed's fit: a knot per sample interpolates
    assert np.max(np.abs(exact(t) - y)) < 1e-9
    smooth = fit_periodic(t, y, period=period, knots=30)
    assert np.sqrt(np.mean((smooth(t) - y) ** 2)) < 0.5e-3  # within 0.5 mm RMS of the data


def test_periodic_spline_derivatives_are_analytic():
    period = 1.2
    t = np.linspace(0, period, 60, endpoint=False)
    y = np.sin(2 * np.pi * t / period)
    s = fit_periodic(t, y, period=period)
    w = 2 * np.pi / period
    probe = np.linspace(0, 3 * period, 77)
    assert s(probe, 1) == pytest.approx(w * np.cos(w * probe), abs=2e-3 * w)
    assert s(probe, 2) == pytest.approx(-w * w * np.sin(w * probe), abs=2e-2 * w * w)


def test_builtin_cycle_and_shank_force():
    cycle = builtin_cycle()
    assert cycle.period == pytest.approx(1.853 - 0.618, abs=0.003)
    assert cycle.stance_fraction == pytest.approx(0.64, abs=0.02)
    # eq. 2.7-2.8: straight vertical leg -> the vertical force; shank horizontal -> the forward force
    assert shank_force(100.0, 700.0, 0.0, 0.0) == pytest.approx(700.0)
    assert shank_force(100.0, 700.0, 0.0, np.pi / 2) == pytest.approx(100.0)
    grid = np.linspace(0, cycle.period, 1000, endpoint=False)
    stance_knee = np.max(cycle.knee(grid[grid < cycle.toe_off]))
    assert stance_knee == pytest.approx(0.82, abs=0.06)  # seed §3.5: 0.82 rad in its reference
