"""The dynamics-mismatch bodies of the paper's appendix, as modifier YAMLs: compiled models against the base."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

import xmorph


def _compiled(name: str) -> mujoco.MjModel:
    return xmorph.get_morphology(name).compile()


def _body(model: mujoco.MjModel, name: str) -> int:
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)


def _subtree_geoms(model: mujoco.MjModel, root: str) -> list[int]:
    root_id, bodies = _body(model, root), set()
    for b in range(model.nbody):
        a = b
        while a > 0 and a != root_id:
            a = model.body_parentid[a]
        if a == root_id:
            bodies.add(b)
    return [g for g in range(model.ngeom) if model.geom_bodyid[g] in bodies]


def _body_geoms(model: mujoco.MjModel, name: str) -> list[int]:
    return [g for g in range(model.ngeom) if model.geom_bodyid[g] == _body(model, name)]


def _capsule_lengths(model: mujoco.MjModel, geoms: list[int]) -> np.ndarray:
    return np.array([2 * model.geom_size[g, 1] for g in geoms])


@pytest.mark.parametrize("name, base, mass, gear", [
    ("heavy_ant", "ant", 2.0, 2.0), ("light_ant", "ant", 0.1, 1.0),
    ("heavy_swimmer", "swimmer", 2.5, 1.0), ("light_swimmer", "swimmer", 0.05, 1.0)])
def test_density_and_gear_bodies(name, base, mass, gear):
    m, b = _compiled(name), _compiled(base)
    np.testing.assert_allclose(m.body_mass, mass * b.body_mass, rtol=1e-6)
    np.testing.assert_allclose(m.actuator_gear[:, 0], gear * b.actuator_gear[:, 0])
    np.testing.assert_allclose(m.geom_size, b.geom_size)  # the shape is the base's


def test_disabled_ant_front_legs_are_three_quarters():
    m, b = _compiled("disabled_ant"), _compiled("ant")
    for leg in ("front_left_leg", "front_right_leg"):
        geoms = _subtree_geoms(b, leg)
        np.testing.assert_allclose(_capsule_lengths(m, geoms), 0.75 * _capsule_lengths(b, geoms), rtol=1e-6)
        np.testing.assert_allclose(m.geom_size[geoms, 0], b.geom_size[geoms, 0])  # radii kept
    for leg in ("back_leg", "right_back_leg"):
        geoms = _subtree_geoms(b, leg)
        np.testing.assert_allclose(_capsule_lengths(m, geoms), _capsule_lengths(b, geoms))
    np.testing.assert_allclose(m.actuator_gear, b.actuator_gear)


def test_disabled_swimmer_first_segment_short_last_long():
    m, b = _compiled("disabled_swimmer"), _compiled("swimmer")
    scale = {"torso": 0.7, "mid": 1.0, "back": 1.2}
    for body, factor in scale.items():
        geoms = _body_geoms(b, body)
        np.testing.assert_allclose(_capsule_lengths(m, geoms), factor * _capsule_lengths(b, geoms), rtol=1e-6)
    # the middle segment hangs where the shortened first one now ends
    np.testing.assert_allclose(m.body_pos[_body(m, "mid")], 0.7 * b.body_pos[_body(b, "mid")], atol=1e-9)


def test_the_authors_swimmer_bodies_in_benchmarks():
    """benchmarks/bodies holds the heavy and disabled swimmers of the authors' code, which
    docs/experiments/mismatch.md measures beside the appendix's: density x3 and gear x2; the first segment x0.8
    and the last x1.2."""
    from pathlib import Path

    from xmorph.morphology import morphology_from_dict
    from xmorph.registry import read_yaml

    folder = Path(__file__).resolve().parents[1] / "benchmarks" / "bodies"
    body = {p.stem: morphology_from_dict(read_yaml(p), str(p)).compile()
            for p in folder.glob("*_swimmer_authors.yaml")}
    b = _compiled("swimmer")
    heavy, disabled = body["heavy_swimmer_authors"], body["disabled_swimmer_authors"]
    np.testing.assert_allclose(heavy.body_mass, 3.0 * b.body_mass, rtol=1e-6)
    np.testing.assert_allclose(heavy.actuator_gear[:, 0], 2.0 * b.actuator_gear[:, 0])
    for name, factor in {"torso": 0.8, "mid": 1.0, "back": 1.2}.items():
        geoms = _body_geoms(b, name)
        np.testing.assert_allclose(_capsule_lengths(disabled, geoms), factor * _capsule_lengths(b, geoms), rtol=1e-6)


@pytest.mark.parametrize("name, task, obs_dim", [
    ("heavy_ant", "Ant-v5", 105), ("light_ant", "Ant-v5", 105), ("disabled_ant", "Ant-v5", 105),
    ("heavy_swimmer", "Swimmer-v5", 8), ("light_swimmer", "Swimmer-v5", 8), ("disabled_swimmer", "Swimmer-v5", 8)])
def test_mismatch_bodies_run_the_standard_gymnasium_task(name, task, obs_dim):
    env = xmorph.make_task_env(name)
    assert env.spec.id == task and env.observation_space.shape == (obs_dim,)
    np.testing.assert_allclose(env.unwrapped.model.body_mass, _compiled(name).body_mass, rtol=1e-6)
    env.reset(seed=0)
    for _ in range(10):
        obs, reward, *_ = env.step(env.action_space.sample())
    assert np.all(np.isfinite(obs)) and np.isfinite(reward)
    env.close()


def test_a_body_without_a_task_says_so():
    with pytest.raises(xmorph.XmorphError, match="names no standard task"):
        xmorph.make_task_env("point")


@pytest.mark.parametrize("name, state_dim", [("heavy_ant", 27), ("light_ant", 27), ("disabled_ant", 27),
                                             ("heavy_swimmer", 8)])
def test_the_task_state_leaves_out_the_ants_contact_forces(name, state_dim):
    """The ant family's state is qpos[2:] and qvel (27 entries); the 78 contact forces that Ant-v5 observes
    after them stay in the policy's input only. A swimmer's state is its whole observation."""
    from xmorph.tasks import GymTask

    task = GymTask(name)
    obs, _ = task.env.reset(seed=0)
    for _ in range(5):
        obs, *_ = task.env.step(task.env.action_space.sample())
    mj = task.env.unwrapped
    assert task.state_dim == state_dim and task.obs_dim == obs.shape[0]
    np.testing.assert_allclose(task.state(obs), np.concatenate([mj.data.qpos[2:], mj.data.qvel])[:state_dim])
    np.testing.assert_array_equal(task.states_from_inputs(np.stack([obs, obs])), np.stack([task.state(obs)] * 2))
    task.close()


def test_task_state_dims_is_checked():
    with pytest.raises(xmorph.XmorphError, match="task_state_dims"):
        xmorph.register_morphology(name="bad_ant", base="ant", task_state_dims=0)
    xmorph.register_morphology(name="wide_ant", base="ant", task_state_dims=200)
    from xmorph.tasks import GymTask

    with pytest.raises(xmorph.XmorphError, match="more than the 105"):
        GymTask("wide_ant")


def _acting(task, at_step: int, change):
    """A policy of zero actions that changes the eval env's state once, before its `at_step`-th action."""
    steps = [0]

    def act(obs):
        steps[0] += 1
        if steps[0] == at_step:
            mj = task.eval_env.unwrapped
            change(mj.data.qpos)
            import mujoco

            mujoco.mj_forward(mj.model, mj.data)
        return np.zeros(task.act_dim)
    return act


def test_a_task_evaluation_says_how_episodes_failed():
    """An ant turned upside down counts as flipped (Ant-v5 does not end its episode); one lifted above 1 m
    ends its episode (Ant-v5's healthy range), which counts as ended early; a body without an upright part
    reports no flips."""
    from xmorph.tasks import GymTask

    task = GymTask("ant")
    standing = task.evaluate(lambda obs: np.zeros(task.act_dim), episodes=1)
    assert standing["flip_rate"] == 0.0 and standing["terminated_rate"] == 0.0 and standing["mean_length"] == 1000

    def upside_down(qpos):
        qpos[3:7] = [0.0, 1.0, 0.0, 0.0]  # half a turn about x

    def lifted(qpos):
        qpos[2] = 1.5

    flipped = task.evaluate(_acting(task, 3, upside_down), episodes=1)
    assert flipped["flip_rate"] == 1.0
    jumped = task.evaluate(_acting(task, 3, lifted), episodes=1)
    assert jumped["terminated_rate"] == 1.0 and jumped["mean_length"] < 10 and jumped["flip_rate"] == 0.0
    task.close()
    swimmer = GymTask("swimmer")
    assert "flip_rate" not in swimmer.evaluate(lambda obs: np.zeros(swimmer.act_dim), episodes=1)
    swimmer.close()


def test_end_on_flip_ends_training_episodes_at_a_flip_and_leaves_the_score_alone():
    from xmorph.tasks import EndOnFlip, make_task

    task = make_task("ant", None, end_on_flip=True)
    assert isinstance(task.env, EndOnFlip) and not isinstance(task.eval_env, EndOnFlip)
    task.env.reset(seed=0)
    _, _, terminated, _, info = task.env.step(np.zeros(task.act_dim))
    assert not terminated and "flipped" not in info
    mj = task.env.unwrapped
    mj.data.qpos[3:7] = [0.0, 1.0, 0.0, 0.0]
    import mujoco

    mujoco.mj_forward(mj.model, mj.data)
    _, _, terminated, truncated, info = task.env.step(np.zeros(task.act_dim))
    assert terminated and not truncated and info["flipped"]
    # the evaluation runs the standard task: a flipped ant goes on to the time limit
    assert task.evaluate(_acting(task, 3, lambda qpos: qpos.__setitem__(slice(3, 7), [0, 1, 0, 0])),
                         episodes=1)["mean_length"] == 1000
    task.close()
    with pytest.raises(xmorph.XmorphError, match="upright part"):
        make_task("swimmer", None, end_on_flip=True)
