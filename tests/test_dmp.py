"""DMP integration and fitting: oracles, properties and reproduction bounds."""

from pathlib import Path

import chex
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hdmpjax import dmp
from hdmpjax.demo.user import load_any
from hdmpjax.dmp import fit, transformation
from hdmpjax.rl.regression import fit_mlp

DT = 1.0 / 125.0


def detour_demo(num: int = 201) -> np.ndarray:
    """A 1.6 s, 125 Hz, 3-D reach with a sideways and upward detour, at rest at both ends."""
    u = np.linspace(0.0, 1.0, num)
    mj = 10 * u**3 - 15 * u**4 + 6 * u**5
    bump = np.sin(np.pi * mj)
    return np.stack([0.2 * mj, 0.1 * mj + 0.1 * bump, 0.05 * mj + 0.08 * bump**2], -1)


def numpy_rollout(K, D, alpha, formulation, x0, g, tau, f_of_s, n, dt):
    """A plain loop over eqs. 1-3 (semi-implicit Euler, forcing at the current phase)."""
    x, v, s = x0.copy(), np.zeros_like(x0), 1.0
    out = [x.copy()]
    for _ in range(n):
        f = f_of_s(s)
        if formulation == "paper":
            a = K * (g - x) - D * v + (g - x0) * f
        elif formulation in ("unscaled", "rotated"):  # "rotated" without a reference
            a = K * (g - x) - D * v + f
        else:
            a = K * (g - x) - D * v - K * (g - x0) * s + K * f
        v = v + dt / tau * a
        x = x + dt / tau * v
        s = s * np.exp(-alpha * dt / tau)
        out.append(x.copy())
    return np.array(out)


@pytest.mark.parametrize("formulation", transformation.FORMULATIONS)
def test_scan_matches_numpy_loop(formulation):
    system = dmp.DMPSystem(formulation=formulation)
    x0, g = np.array([0.0, 0.1, -0.2]), np.array([0.3, -0.1, 0.05])
    w = np.array([1.0, -2.0, 3.0])

    def f_np(s):
        return w * np.sin(3.0 * s) * s

    got = dmp.rollout(
        system,
        lambda s: jnp.asarray(w) * jnp.sin(3.0 * s) * s,
        jnp.asarray(x0),
        jnp.asarray(g),
        1.2,
        jnp.ones(3, bool),
        150,
        DT,
        integrator="euler",
    )
    want = numpy_rollout(system.K, system.D, system.alpha, formulation, x0, g, 1.2, f_np, 150, DT)
    np.testing.assert_allclose(np.asarray(got), want, atol=2e-6)


def test_zero_forcing_converges_to_goal():
    x0, g = jnp.array([0.0, 0.5]), jnp.array([1.0, -0.5])
    xs = dmp.rollout(
        dmp.DMPSystem(), lambda s: jnp.zeros(2), x0, g, 1.0, jnp.ones(2, bool), 500, 0.01
    )
    np.testing.assert_allclose(np.asarray(xs[-1]), np.asarray(g), atol=1e-4)


def test_tau_two_is_time_stretched_tau_one():
    system = dmp.DMPSystem()
    x0, g = jnp.zeros(3), jnp.array([0.2, 0.1, -0.1])
    fn = lambda s: jnp.array([30.0, -20.0, 10.0]) * jnp.sin(6.0 * s)  # noqa: E731
    fast = dmp.rollout(system, fn, x0, g, 1.0, jnp.ones(3, bool), 1000, 0.001)
    slow = dmp.rollout(system, fn, x0, g, 2.0, jnp.ones(3, bool), 2000, 0.001)
    np.testing.assert_allclose(np.asarray(slow[::2]), np.asarray(fast), atol=1e-6)  # RK4
    assert float(jnp.max(jnp.abs(slow[500] - fast[500]))) > 1e-2  # not trivially equal


def test_forcing_is_taken_at_the_phase_of_the_integrated_step():
    """Tabulated eq. 4 targets reproduce the demo exactly; shifted one step ahead they do not."""
    system = dmp.DMPSystem()
    demo = jnp.asarray(detour_demo())
    task = fit.task_from_positions(demo, DT)
    target = fit.forcing_target(system, task, demo, DT)

    def run(fs):
        def body(state, f):
            nxt = transformation.step(system, task.x0, task.g, task.tau, task.scaled, state, f, DT)
            return nxt, nxt.x

        init = dmp.DMPState(x=task.x0, v=jnp.zeros(3), s=jnp.ones(()))
        return jnp.concatenate([task.x0[None], jax.lax.scan(body, init, fs)[1]])

    exact = fit.rmse(run(target), demo)
    ahead = fit.rmse(run(jnp.concatenate([target[1:], target[-1:]])), demo)
    assert exact < 1e-5
    assert ahead > 10 * max(exact, 1e-5)


def test_rk4_matches_a_fine_ode_solution():
    """RK4 at the demo's step against scipy's adaptive solver of eqs. 1-3 (rtol 1e-10)."""
    from scipy.integrate import solve_ivp

    system = dmp.DMPSystem()
    x0, g, tau = np.array([0.0, 0.1, -0.2]), np.array([0.3, -0.1, 0.05]), 1.2
    w = np.array([1.0, -2.0, 3.0])

    def rhs(t, y):
        x, v = y[:3], y[3:]
        s = np.exp(-system.alpha * t / tau)
        a = system.K * (g - x) - system.D * v + (g - x0) * w * np.sin(3.0 * s) * s
        return np.concatenate([v, a]) / tau

    t = np.arange(151) * DT
    ref = solve_ivp(rhs, (0, t[-1]), np.r_[x0, 0, 0, 0], t_eval=t, rtol=1e-10, atol=1e-12)
    fn = lambda s: jnp.asarray(w) * jnp.sin(3.0 * s) * s  # noqa: E731
    got = dmp.rollout(system, fn, jnp.asarray(x0), jnp.asarray(g), tau, jnp.ones(3, bool), 150, DT)
    np.testing.assert_allclose(np.asarray(got), ref.y[:3].T, atol=1e-6)


DEMOS = sorted((Path(__file__).resolve().parents[1] / "experiments" / "demos").glob("*"))


def _demo_positions(name: str) -> tuple[np.ndarray, float]:
    if name == "detour":
        return detour_demo(), DT
    demo = load_any(next(p for p in DEMOS if p.name == name), None)
    return np.asarray(demo.position), float(demo.dt)


@pytest.mark.parametrize("step", ["own", "1ms", "2x"])
@pytest.mark.parametrize("name", ["detour", *[p.name for p in DEMOS]])
def test_rbf_fit_reproduces_each_demo_at_any_step_within_0_1mm(name, step):
    """``fit_rbf``'s continuous fit integrated with RK4 at the demo's step, at 1 ms and at twice
    the step (compared at the demo's samples; 100 RBFs for the 10.8 s pick-and-place demos,
    50 for the rest; measured 0.002-0.054 mm)."""
    system = dmp.DMPSystem()
    pos, dt = _demo_positions(name)
    basis = 100 if len(pos) > 1000 else 50
    rbf = dmp.fit_rbf(system, jnp.asarray(pos), dt, num_basis=basis)
    run_dt = {"own": dt, "1ms": 1e-3, "2x": 2 * dt}[step]
    assert dmp.reproduction_rmse(system, rbf, pos, dt, run_dt) <= 1e-4


def test_euler_fit_is_exact_at_its_own_step_only():
    """The step-exact fit the RL experiments use: exact at the demo's step, 0.7 mm off at 1 ms."""
    system = dmp.DMPSystem()
    demo = detour_demo()
    rbf = dmp.fit_rbf(system, jnp.asarray(demo), DT, num_basis=50, integrator="euler")
    assert rbf.integrator == "euler"
    assert dmp.reproduction_rmse(system, rbf, demo, DT, DT) < 1e-6
    assert dmp.reproduction_rmse(system, rbf, demo, DT, 1e-3) > 3e-4


def _moved_bump(amplitude: float, delta: float, formulation: str = "paper"):
    """(demo, path): a 1-D demo (a 5 cm bump over a net move of ``amplitude``) and its fit
    rolled out to a goal ``delta`` further."""
    u = np.linspace(0.0, 1.0, 201)
    mj = 10 * u**3 - 15 * u**4 + 6 * u**5
    demo = (amplitude * mj + 0.05 * np.sin(np.pi * mj))[:, None]
    system = dmp.DMPSystem(formulation=formulation)
    rbf = dmp.fit_rbf(system, jnp.asarray(demo), DT, num_basis=30)
    moved = rbf.replace(task=rbf.task.replace(g=rbf.task.g + delta))
    return demo[:, 0], np.asarray(moved.rollout(system, 200, DT))[:, 0]


@pytest.mark.parametrize("delta", [0.05, -0.03])
def test_amplitude_guard_has_no_cliff_at_the_threshold(delta):
    """Around ``min_amplitude`` (1 cm) the moved DMP's path changes continuously with the
    demo's amplitude A (the old hard switch jumped by 0.22 m between A = 0.99 and 1.01 cm for
    delta = 5 cm); below 0.5 cm it is the ``unscaled`` DMP, from 1 cm on eq. 1 exactly."""
    _, below = _moved_bump(0.0099, delta)
    _, above = _moved_bump(0.0101, delta)
    assert np.max(np.abs(below - above)) < 0.05 * np.max(np.abs(above))
    np.testing.assert_allclose(
        _moved_bump(0.004, delta)[1], _moved_bump(0.004, delta, "unscaled")[1], atol=1e-6
    )
    demo, path = _moved_bump(0.02, delta)  # eq. 1: the demo path scaled by (A + delta) / A
    np.testing.assert_allclose(path, demo * (0.02 + delta) / 0.02, atol=1e-4)


def test_more_basis_functions_than_samples_is_refused():
    with pytest.raises(ValueError, match="num_basis=300 exceeds the 201 forcing targets"):
        dmp.fit_rbf(dmp.DMPSystem(), jnp.asarray(detour_demo()), DT, num_basis=300)
    with pytest.raises(ValueError, match="unknown DMP integrator 'midpoint'"):
        dmp.fit_rbf(dmp.DMPSystem(), jnp.asarray(detour_demo()), DT, integrator="midpoint")


@pytest.mark.parametrize("formulation", transformation.FORMULATIONS)
def test_rbf_fit_reproduces_detour_demo_within_1mm(formulation):
    system = dmp.DMPSystem(formulation=formulation)
    demo = detour_demo()
    rbf = dmp.fit_rbf(system, demo, DT, num_basis=50)
    ys = dmp.rollout_task(system, rbf.task, rbf.forcing, demo.shape[0] - 1, DT)
    chex.assert_shape(rbf.weights, (demo.shape[1], 50))
    chex.assert_shape(ys, demo.shape)
    assert dmp.rmse(ys, demo) <= 1e-3


def test_mlp_fit_reproduces_detour_demo_within_1mm():
    """The paper's network fit (3 x 32 ReLU, Adam lr 1e-4, eps 1e-3); measured 0.02 mm."""
    system = dmp.DMPSystem()
    demo = detour_demo()
    net, losses = jax.jit(lambda k: fit_mlp(k, system, demo, DT))(jax.random.PRNGKey(0))
    ys = dmp.rollout_task(system, net.task, net.forcing, demo.shape[0] - 1, DT, "euler")
    chex.assert_tree_all_finite((net.variables, losses))
    chex.assert_shape(ys, demo.shape)
    assert float(losses[-1]) < 1e-2 * float(losses[0])
    assert dmp.rmse(ys, demo) <= 1e-3


def test_equal_height_dimension_keeps_its_shape_under_paper_scaling():
    """z starts and ends at 5 cm with a 10 cm lift between: (g - x0) = 0 must not erase it."""
    u = np.linspace(0.0, 1.0, 151)
    mj = 10 * u**3 - 15 * u**4 + 6 * u**5
    demo = np.stack([0.2 * mj, np.zeros_like(u), 0.05 + 0.1 * np.sin(np.pi * mj)], -1)
    system = dmp.DMPSystem(formulation="paper")
    rbf = dmp.fit_rbf(system, demo, DT)
    assert not bool(rbf.task.scaled[2]) and bool(rbf.task.scaled[0])
    ys = dmp.rollout_task(system, rbf.task, rbf.forcing, 150, DT)
    assert dmp.rmse(ys, demo) <= 1e-3
    moved = rbf.task.replace(g=rbf.task.g + jnp.array([0.1, 0.0, 0.0]))
    ys = dmp.rollout_task(system, moved, rbf.forcing, 150, DT)
    assert float(jnp.max(ys[:, 2])) > 0.14  # the lift survives a changed goal


def test_shape_mismatches_are_named_not_broadcast():
    """A forcing term of the wrong length, mismatched start / goal and a 1-D demonstration raise
    chex's AssertionError naming the shapes (the forcing one would broadcast silently)."""
    system, x0, mask = dmp.DMPSystem(), jnp.zeros(3), jnp.ones(3, bool)
    with pytest.raises(AssertionError, match=r"forcing\(s\) must return one value per dim"):
        dmp.rollout(system, lambda s: jnp.ones(1), x0, jnp.ones(3), 1.0, mask, 10, DT)
    with pytest.raises(AssertionError, match=r"\(3,\).*\(2,\)"):
        dmp.rollout(system, lambda s: jnp.ones(3), x0, jnp.ones(2), 1.0, mask, 10, DT)
    with pytest.raises(AssertionError, match="rank"):
        dmp.fit_rbf(system, detour_demo()[:, 0], DT)


def test_changed_goal_is_reached_and_shape_scales():
    system = dmp.DMPSystem()
    demo = detour_demo()
    rbf = dmp.fit_rbf(system, demo, DT)
    new_goal = rbf.task.g + jnp.array([0.05, -0.05, 0.1])
    ys = dmp.rollout_task(system, rbf.task.replace(g=new_goal), rbf.forcing, 200, DT)
    np.testing.assert_allclose(np.asarray(ys[-1]), np.asarray(new_goal), atol=2e-3)
    assert dmp.rmse(ys, demo) > 0.02


def test_vmap_over_goals_equals_loop():
    system = dmp.DMPSystem()
    demo = detour_demo()
    rbf = dmp.fit_rbf(system, demo, DT)
    goals = rbf.task.g[None] + 0.05 * jax.random.normal(jax.random.PRNGKey(1), (4, 3))
    one = lambda g: dmp.rollout_task(system, rbf.task.replace(g=g), rbf.forcing, 200, DT)  # noqa: E731
    batched = jax.vmap(one)(goals)
    looped = jnp.stack([one(g) for g in goals])
    np.testing.assert_allclose(np.asarray(batched), np.asarray(looped), atol=1e-6)


def test_rollout_gradient_matches_finite_differences():
    system = dmp.DMPSystem()
    demo = detour_demo(101)
    rbf = dmp.fit_rbf(system, demo, DT, num_basis=10)

    def loss(weights):
        ys = dmp.rollout_task(
            system, rbf.task, lambda s: rbf.replace(weights=weights).forcing(s), 100, DT
        )
        return jnp.sum(ys[60] ** 2)

    w = rbf.weights.astype(jnp.float32)
    grad = jax.grad(loss)(w)
    direction = jax.random.normal(jax.random.PRNGKey(2), w.shape)
    h = 1e-2
    fd = (loss(w + h * direction) - loss(w - h * direction)) / (2 * h)
    np.testing.assert_allclose(float(jnp.sum(grad * direction)), float(fd), rtol=2e-2)


def test_rotated_formulation_turns_and_stretches_the_shape_with_the_goal():
    """With the goal turned by R (1 rad about an axis normal to the demonstrated displacement,
    so R is the smallest such turn) and the displacement stretched by 1.5, the
    "rotated" DMP traces x0 + 1.5 R (demo - x0) (the exact invariance, up to float32), where the
    "unscaled" one keeps the shape's world direction and loops; at the demonstrated goal both
    are the same DMP."""
    system = dmp.DMPSystem(formulation="rotated")
    demo = detour_demo()
    rbf = dmp.fit_rbf(dmp.DMPSystem(formulation="unscaled"), demo, DT, num_basis=50)
    x0, g_d = rbf.task.x0, rbf.task.g
    d = np.asarray(g_d - x0, np.float64)
    axis = np.cross(d, [0.0, 0.0, 1.0])  # a turn about an axis normal to d is the smallest one
    u = axis / np.linalg.norm(axis)
    ux = np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])
    rot = np.eye(3) + np.sin(1.0) * ux + (1.0 - np.cos(1.0)) * ux @ ux  # 1 rad about u
    rot = jnp.asarray(rot, jnp.float32)
    g = x0 + 1.5 * rot @ (g_d - x0)

    def roll(system, goal, reference):
        args = (rbf.forcing, x0, goal, rbf.task.tau, rbf.task.scaled, demo.shape[0] - 1, DT)
        return dmp.rollout(system, *args, reference=reference)

    same = roll(system, g_d, g_d - x0)
    unscaled = roll(dmp.DMPSystem(formulation="unscaled"), g_d, None)
    np.testing.assert_allclose(np.asarray(same), np.asarray(unscaled), atol=1e-6)
    want = x0[None] + 1.5 * (jnp.asarray(demo, jnp.float32) - x0[None]) @ rot.T
    turned = roll(system, g, g_d - x0)
    assert float(jnp.max(jnp.abs(turned - want))) < 1e-3  # the fit's own error is < 1 mm
    kept = roll(dmp.DMPSystem(formulation="unscaled"), g, None)
    assert float(jnp.max(jnp.abs(kept - want))) > 0.02


@pytest.mark.parametrize("formulation", ["paper", "unscaled", "pastor", "rotated"])
def test_each_formulation_moves_the_path_with_the_goal_as_documented(formulation):
    """A new goal through the public API (``fit_rbf`` -> ``task.replace(g=...)`` ->
    ``rollout_task``): eq. 1 is linear in (x - x0, g - x0, f), so each formulation's rule is exact.
    ``paper``: each scaled dimension's path scales by its amplitude ratio; ``unscaled`` and
    ``pastor``: f stays in world units, the path moves by the forcing-free response to the goal
    step (Pastor's with its s-term); ``rotated``: the path turns and stretches with the
    start-goal span (``span_map``)."""
    from hdmpjax.demo import ur3_demos

    pos = np.asarray(ur3_demos.detour_reach(0).position)
    dt, n = 0.008, len(pos) - 1
    system = dmp.DMPSystem(formulation=formulation)
    rbf = dmp.fit_rbf(system, pos, dt, num_basis=50)
    task = rbf.task
    x0, g = np.asarray(task.x0), np.asarray(task.g)
    c, s = np.cos(0.5), np.sin(0.5)
    g2 = x0 + 1.5 * np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ (g - x0)
    moved_task = task.replace(g=jnp.asarray(g2, task.g.dtype))
    base = np.asarray(dmp.rollout_task(system, task, rbf.forcing, n, dt))
    moved = np.asarray(dmp.rollout_task(system, moved_task, rbf.forcing, n, dt))
    assert dmp.rmse(base, pos) < 1e-5  # the fit itself

    def free(t):  # the same task without a forcing term
        return np.asarray(dmp.rollout_task(system, t, lambda _: jnp.zeros(3), n, dt))

    if formulation == "paper":
        ratio = np.where(np.asarray(task.scaled), (g2 - x0) / (g - x0), 1.0)
        unscaled_dims = ~np.asarray(task.scaled)  # these keep f in world units
        predicted = x0 + ratio * (base - x0)
        predicted[:, unscaled_dims] = (base + free(moved_task) - free(task))[:, unscaled_dims]
    elif formulation in ("unscaled", "pastor"):
        predicted = base + free(moved_task) - free(task)
    else:
        span = transformation.span_map(jnp.asarray(g - x0), jnp.asarray(g2 - x0), jnp.ones(3, bool))
        predicted = x0 + (base - x0) @ np.asarray(span).T
    np.testing.assert_allclose(moved, predicted, atol=2e-6)
    assert np.abs(moved - base).max() > 0.05  # the goal change moved the path


def test_a_batch_of_demos_fits_in_one_call_like_one_at_a_time():
    """``fit_rbf_batch``: 8 demonstrations (the detour moved and stretched) in one compiled call
    give the weights of separate ``fit_rbf`` calls, and each reproduces its own demo."""
    from hdmpjax.demo import ur3_demos

    pos = np.asarray(ur3_demos.detour_reach(0).position)
    rng = np.random.default_rng(0)
    batch = pos[None] * rng.uniform(0.8, 1.2, (8, 1, 3)) + rng.normal(0, 0.05, (8, 1, 3))
    system = dmp.DMPSystem(formulation="unscaled")
    fits = dmp.fit_rbf_batch(system, jnp.asarray(batch), 0.008, num_basis=30)
    chex.assert_shape(fits.weights, (8, 3, 30))
    for k in (0, 7):
        one = dmp.fit_rbf(system, jnp.asarray(batch[k]), 0.008, num_basis=30)
        np.testing.assert_allclose(fits.weights[k], one.weights, rtol=1e-3, atol=1e-3)  # f32 solves
        mine = jax.tree_util.tree_map(lambda leaf, k=k: leaf[k], fits)
        path = dmp.rollout_task(system, mine.task, mine.forcing, len(pos) - 1, 0.008)
        assert dmp.rmse(path, batch[k]) < 1e-4
