"""Seed 002 VMR controller (controllers.vmr)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from leg_testbench.controllers import vmr


def test_ankle_laws_as_printed():
    p = vmr.VMRAnkleParams()
    sol, ta, gas = vmr.ankle_stimulation(p, True, 0.5, 0.3, 0.4, 0.82)
    assert sol == pytest.approx(0.01 + 1.2 * 0.5)
    assert ta == 0.0  # 0.01 + 1.1·0.10 − 0.4·0.4 < 0: clipped
    assert gas == pytest.approx(0.01 + 1.1 * 0.3)
    sol, ta, gas = vmr.ankle_stimulation(p, False, 0.5, 0.3, 0.4, 0.82)
    assert (sol, gas) == (0.01, 0.01)
    assert ta == pytest.approx(0.01 + 1.1 * 0.10)  # no SOL inhibition in swing


def test_stance_threshold_is_10_newton_and_sol_reflex_reacts_one_delay_later():
    c = vmr.VMRAnkleController(period=1e-3)
    q = np.array([0.0, 0.1, 0.05])
    c.reset(q)
    u_sol, stance, f_sol = [], [], []
    fmax = c.muscles.params.f_max[c.i_sol]
    for k in range(80):
        f_sol.append(c.muscles.force[c.i_sol] / fmax)  # what the tick pushes into the delay line
        c.step(q, 9.9 if k < 20 else 10.1)
        stance.append(c.stance)
        u_sol.append(c.u[c.i_sol])
    assert not stance[19] and stance[20]
    assert u_sol[19] == 0.01
    for k in (20, 40, 79):  # stance: force feedback on F_SOL exactly 20 ticks (20 ms) back
        assert u_sol[k] == pytest.approx(0.01 + 1.2 * f_sol[k - 20], rel=1e-12)
    assert f_sol[40] != pytest.approx(f_sol[20], rel=1e-3)  # the force did change, so the lag is tested


def test_delay_line_reads_exactly_k_ticks_back():
    line = vmr.DelayLine(20)
    for k in range(50):
        line.push(float(k))
    assert line.read(0) == 49 and line.read(20) == 29


def test_ankle_controller_plantarflexes_in_stance():
    c = vmr.VMRAnkleController(period=1e-3)
    q = np.array([0.0, 0.1, 0.1])  # dorsiflexed ankle stretches SOL/GAS
    c.reset(q)
    for _ in range(400):
        tq = c.step(q, 700.0)
    assert tq[2] < -20.0  # plantarflexion torque (natural convention: negative)


def test_knee_hip_reconstruction_signs():
    p = vmr.VMRKneeHipParams()
    common = dict(f_vas=0.3, knee_flexion=0.5, knee_flexion_rate=0.0, load_ipsi=1.0, load_contra=0.0,
                  theta_to=0.0, f_ham=0.2, f_glu=0.2, lce_hfl=0.65, lce_ham=0.85)
    fwd = vmr.knee_hip_stimulation(p, True, 0.0, theta=math.radians(16), theta_rate=0.0, **common)
    back = vmr.knee_hip_stimulation(p, True, 0.0, theta=math.radians(-4), theta_rate=0.0, **common)
    assert fwd["HAM"] > back["HAM"] and fwd["GLU"] > back["GLU"] and fwd["HFL"] < back["HFL"]
    ds = vmr.knee_hip_stimulation(p, True, 1.0, theta=math.radians(6), theta_rate=0.0, **common)
    single = vmr.knee_hip_stimulation(p, True, 0.0, theta=math.radians(6), theta_rate=0.0, **common)
    assert ds["HFL"] - single["HFL"] == pytest.approx(0.25)
    straight = dict(common, knee_flexion=0.05, knee_flexion_rate=-1.0)
    inh = vmr.knee_hip_stimulation(p, True, 0.0, theta=0.1, theta_rate=0.0, **straight)
    assert inh["VAS"] == pytest.approx(0.08 + 1.2 * 0.3 - 2.0 * (math.radians(10) - 0.05))


# --- Geyer–Herr referencing and the passive moments (issue 17) --------------------------------------------
def riener_edrich_1999(hip_deg: float, knee_deg: float, ankle_deg: float) -> np.ndarray:
    """Passive joint moments (hip, knee, ankle) [N m; flexion, flexion, dorsiflexion > 0] of relaxed subjects,
    Riener & Edrich (1999) J. Biomech. 32:539-544, as transcribed in ../shared/reference/passive_moments.md
    (ankle sign flipped so that dorsiflexion is positive; knee extension-limit term exp(2.220 - 0.150 k))."""
    h, k, a = hip_deg, knee_deg, ankle_deg
    hip = math.exp(1.4655 - 0.0034 * k - 0.0750 * h) - math.exp(1.3403 - 0.0226 * k + 0.0305 * h) + 8.072
    knee = (math.exp(1.800 + 0.0460 * a - 0.0352 * k + 0.0217 * h) - math.exp(-3.971 + 0.0004 * a + 0.0495 * k - 0.0128 * h)
            - 4.820 + math.exp(2.220 - 0.150 * k))
    ankle = math.exp(-7.9763 - 0.1949 * a + 0.0008 * k) - math.exp(2.1016 + 0.0843 * a - 0.0176 * k) + 1.792
    return np.array([hip, knee, ankle])


GH_SET = ("SOL", "TA", "GAS", "VAS", "HAM", "GLU", "HFL")
# the walking range of passive_moments.md: knee 0-65 deg, hip -20 to +30 deg, ankle -20 to +15 deg
WALK_GRID = [(h, k, a) for h in (-20, -10, 0, 10, 20, 30) for k in (0, 15, 30, 45, 60, 65) for a in (-20, -10, 0, 10, 15)]


def test_riener_edrich_transcription_matches_the_reference_table():
    # passive_moments.md's table (computed there from the same equations)
    for k, m in zip((0, 20, 40, 60, 90), (10.4, -1.4, -3.5, -4.5, -6.2)):
        assert riener_edrich_1999(0, k, 0)[1] == pytest.approx(m, abs=0.05)
    for a, m in zip((-30, -10, 0, 10, 20), (1.3, -1.7, -6.4, -17.2, -42.4)):
        assert riener_edrich_1999(0, 0, a)[2] == pytest.approx(m, abs=0.05)
    for h, m in zip((-20, 0, 30, 60), (25.4, 8.6, -1.0, -15.7)):
        assert riener_edrich_1999(h, 0, 0)[0] == pytest.approx(m, abs=0.05)


def test_gh_referencing_puts_the_optimum_at_phi_ref_with_cosine_lever_arms():
    """GH2010 (reference §1.6, §2): l_MTU = l_opt + l_slack at φ_ref; r = r0 cos(φ − φ_max) at ankle and knee."""
    params, geometry = vmr.gh_referenced_muscles(GH_SET)
    m = vmr.ReferencedVMRMuscles(params, geometry)
    i = {n: params.index(n) for n in GH_SET}
    # VAS: φ_ref knee 125° = 55° flexion; l_MTU = l_opt + l_slack there, so at 1 % activation the CE sits at
    # its optimum less the tendon's stretch under 0.01 F_max (strain u_max √0.01 of the 0.23 m slack)
    m.reset(np.radians([0.0, 55.0, 0.0]), 0.01)
    assert m.lm[i["VAS"]] == pytest.approx(0.08 + 0.23, abs=1e-12)
    assert m.lce_norm[i["VAS"]] == pytest.approx(1.0 - 0.04 * 0.1 * 0.23 / 0.08, abs=1e-3)
    # lever arms, natural sense (VAS extends the knee: negative): r0 at φ_max = 165° (15° flexion),
    # r0 cos 40° at 55° flexion; SOL plantarflexes: r0 cos 20° at 0° (φ = 90°, φ_max 110°)
    m.geometry(np.radians([0.0, 15.0, 0.0]))
    assert m.arms[i["VAS"], 1] == pytest.approx(-0.06)
    m.geometry(np.radians([0.0, 55.0, 0.0]))
    assert m.arms[i["VAS"], 1] == pytest.approx(-0.06 * math.cos(math.radians(40.0)))
    assert m.arms[i["SOL"], 2] == pytest.approx(-0.05 * math.cos(math.radians(20.0)))
    assert m.arms[i["HFL"], 0] == pytest.approx(0.10) and m.arms[i["GLU"], 0] == pytest.approx(-0.10)
    # SOL: φ_ref ankle 80° = 10° dorsiflexion; TA: 110° = 20° plantarflexion
    for name, q in (("SOL", [0.0, 0.0, 10.0]), ("TA", [0.0, 0.0, -20.0])):
        m.geometry(np.radians(q))
        assert m.lm[i[name]] == pytest.approx(params.l_opt[i[name]] + params.see_slack[i[name]], abs=1e-12)


def _shipped_sets():
    from leg_testbench.controllers.indego_exo import knee_hip_muscles
    from leg_testbench.muscles import VMRMuscles

    yield "GH set", vmr.ReferencedVMRMuscles(*vmr.gh_referenced_muscles(GH_SET)), (0, 1, 2)
    yield "indego-walk exo (hip, knee)", vmr.ReferencedVMRMuscles(*knee_hip_muscles()), (0, 1)
    yield "indego-biodex virtual ankle", VMRMuscles(vmr.seed_arm_referenced_muscles(("SOL", "TA", "GAS"))), (2,)


@pytest.mark.parametrize("label, muscles, joints", list(_shipped_sets()), ids=lambda x: x if isinstance(x, str) else "")
def test_passive_moments_at_1pct_activation_stay_within_riener_edrich(label, muscles, joints):
    """The muscles are part of the passive structures Riener & Edrich measured (with ligaments and joint
    capsule, e.g. the hip's constant 8.07 N m and the knee's extension-limit term): over the walking range
    the set's 1 %-activation moment is no larger than the measured whole, to 5 N m (an estimate of the
    curve's accuracy), and it is restoring (its moment falls as the joint angle grows, as R&E's). Checked
    on the GH set and on the sets the Indego controllers ship, at the joints they drive."""
    m, js = muscles, list(joints)
    for h, k, a in WALK_GRID:
        ours = vmr.static_moments(m, np.radians([h, k, a]), 0.01)[js]
        re = riener_edrich_1999(h, k, a)[js]
        assert np.all(np.abs(ours) <= np.abs(re) + 5.0), (label, (h, k, a), ours, re)
    for j, sweep in enumerate(((-20, 0, 30), (0, 30, 65), (-20, 0, 15))):
        if j not in js:
            continue
        moments = []
        for x in sweep:
            q = [0.0, 20.0, 0.0]
            q[j] = x
            moments.append(vmr.static_moments(m, np.radians(q), 0.01)[j])
        assert moments[0] > moments[1] > moments[2], (label, j, moments)


def test_the_passive_check_rejects_the_sets_referenced_at_zero_angles():
    """The check discriminates: ``vmr_leg_muscles`` puts every optimum at 0° (straight knee, neutral ankle)
    with constant arms; at 1 % activation its vasti give hundreds of N m at 40° knee flexion and its ankle
    set more than R&E's whole passive ankle at 15° dorsiflexion."""
    from leg_testbench.muscles import VMRMuscles, vmr_leg_muscles

    knee = vmr.static_moments(VMRMuscles(vmr_leg_muscles(("VAS", "HAM", "GAS"))), np.radians([0.0, 40.0, 0.0]), 0.01)[1]
    assert abs(knee) > abs(riener_edrich_1999(0, 40, 0)[1]) + 100.0
    ankle = vmr.static_moments(VMRMuscles(vmr_leg_muscles(("SOL", "TA", "GAS"))), np.radians([0.0, 0.0, 15.0]), 0.01)[2]
    assert abs(ankle) > abs(riener_edrich_1999(0, 0, 15)[2]) + 5.0


def test_referenced_muscles_hold_their_static_moment_when_held_still():
    """The Rosenbrock muscles on the GH geometry, held at q with u = a: the torque stays the static one."""
    params, geometry = vmr.gh_referenced_muscles(GH_SET)
    m = vmr.ReferencedVMRMuscles(params, geometry)
    q = np.radians([10.0, 60.0, 12.0])
    static = vmr.static_moments(m, q, 0.01)
    m.reset(q, 0.01)
    for _ in range(200):
        tau = m.step(q, np.full(params.n, 0.01), 1e-3, 2)
    assert np.allclose(tau, static, atol=0.05)
