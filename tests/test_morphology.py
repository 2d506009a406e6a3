import mujoco
import numpy as np
import pytest

import xmorph
from xmorph.bodies import BodyEnv
from xmorph.errors import SpecError, XmorphError
from xmorph.morphology import MJCFCompileError, Morphology, get_morphology, load_morphology_dir

DATA = __import__("pathlib").Path(__file__).parent / "data"


def _ids(model, kind, names):
    return [mujoco.mj_name2id(model, kind, n) for n in names]


def test_builtins_listed():
    assert {"point", "ant"} <= set(xmorph.list_morphologies())
    ant = get_morphology("ant")
    assert ant.frame_skip == 5 and ant.maze_cell_size == 4.0
    assert ant.compile().nu == 8
    assert abs(ant.control_dt - 0.05) < 1e-12 and abs(get_morphology("point").control_dt - 0.01) < 1e-12


def test_density_and_gear_modifiers_change_compiled_model():
    base = get_morphology("ant").compile()
    heavy = xmorph.register_morphology(name="t_heavy_ant", base="ant", modify={"density": 2.0, "gear": 2.0})
    model = heavy.compile()
    np.testing.assert_allclose(model.body_mass, 2.0 * base.body_mass, rtol=1e-6)
    np.testing.assert_allclose(model.actuator_gear[:, 0], 2.0 * base.actuator_gear[:, 0])
    np.testing.assert_allclose(model.geom_size, base.geom_size)  # shape untouched


def test_per_body_mass_and_per_joint_gear():
    base = get_morphology("ant").compile()
    m = xmorph.register_morphology(name="t_partial_ant", base="ant",
                                   modify={"mass": {"front_left_leg": 3.0}, "gear": {"hip_1": 0.5}}).compile()
    leg_bodies = ["front_left_leg", "aux_1"]
    for b in _ids(m, mujoco.mjtObj.mjOBJ_BODY, leg_bodies):
        assert m.body_mass[b] == pytest.approx(3.0 * base.body_mass[b])
    torso = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "torso")
    assert m.body_mass[torso] == pytest.approx(base.body_mass[torso])
    hip1 = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "hip_1")
    for a in range(m.nu):
        expected = 0.5 if m.actuator_trnid[a, 0] == hip1 else 1.0
        assert m.actuator_gear[a, 0] == pytest.approx(expected * base.actuator_gear[a, 0])


def test_limb_length_scales_the_whole_leg_and_keeps_radius():
    base = get_morphology("ant").compile()
    m = xmorph.register_morphology(name="t_short_front", base="ant",
                                   modify={"length": {"front_left_leg": 0.75}}).compile()
    leg = _ids(m, mujoco.mjtObj.mjOBJ_GEOM, ["aux_1_geom", "left_leg_geom", "left_ankle_geom"])
    other = _ids(m, mujoco.mjtObj.mjOBJ_GEOM, ["aux_2_geom", "right_ankle_geom"])
    for g in leg:
        assert m.geom_size[g, 1] == pytest.approx(0.75 * base.geom_size[g, 1])  # capsule half-length
        assert m.geom_size[g, 0] == pytest.approx(base.geom_size[g, 0])  # radius kept
    for g in other:
        assert m.geom_size[g, 1] == pytest.approx(base.geom_size[g, 1])
    aux1 = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "aux_1")
    np.testing.assert_allclose(m.body_pos[aux1], 0.75 * base.body_pos[aux1])
    assert m.body_mass[aux1] < base.body_mass[aux1]  # shorter capsule, same density: lighter


def test_segment_length_scales_one_body_only():
    base = get_morphology("ant").compile()
    m = xmorph.register_morphology(name="t_seg", base="ant",
                                   modify={"segment_length": {"aux_1": 2.0}}).compile()
    g_own, g_child = _ids(m, mujoco.mjtObj.mjOBJ_GEOM, ["left_leg_geom", "left_ankle_geom"])
    assert m.geom_size[g_own, 1] == pytest.approx(2.0 * base.geom_size[g_own, 1])
    assert m.geom_size[g_child, 1] == pytest.approx(base.geom_size[g_child, 1])


def test_user_yaml_long_leg_ant_loads_builds_and_runs(tmp_path, monkeypatch):
    load_morphology_dir(DATA)
    morph = get_morphology("long_leg_ant")
    base = get_morphology("ant").compile()
    model = morph.compile()
    ankle = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "left_ankle_geom")
    assert model.geom_size[ankle, 1] == pytest.approx(1.3 * base.geom_size[ankle, 1])
    env = xmorph.make_maze_env("long_leg_ant", "umaze")
    obs, _ = env.reset(seed=0)
    for _ in range(20):
        obs, *_ = env.step(env.action_space.sample())
    assert obs["observation"].shape == (27,)
    assert env.spec.id == "xmorph/LongLegAntMaze-UMaze-v0"
    env.close()


def test_morphology_path_env_var(tmp_path, monkeypatch):
    (tmp_path / "wide.yaml").write_text("name: t_envvar_ant\nbase: ant\nmodify: {density: 1.5}\n")
    import xmorph.morphology as mm

    monkeypatch.setenv(mm.PATH_ENV_VAR, str(tmp_path))
    assert "t_envvar_ant" in xmorph.list_morphologies()


def test_a_body_in_the_env_var_folder_may_build_on_any_built_in_one(tmp_path):
    """In a fresh process (a suite's Ray worker) the built-in folder loads fully before the env var's folders:
    registering the first built-in body used to start on them, before their bases were there."""
    import os
    import subprocess
    import sys

    import xmorph.morphology as mm

    (tmp_path / "stiff.yaml").write_text("name: t_envvar_swimmer\nbase: light_swimmer\nmodify: {gear: 2.0}\n")
    done = subprocess.run([sys.executable, "-c", "import xmorph; print(xmorph.get_morphology('t_envvar_swimmer').base)"],
                          env={**os.environ, mm.PATH_ENV_VAR: str(tmp_path)}, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "light_swimmer"


def test_a_body_registered_from_its_yaml_hands_on_that_file_and_not_the_files_beside_it(tmp_path):
    """A suite's Ray workers see the bodies this process registered through the env var. A YAML registered by
    its path hands on that file alone: its folder may hold files this process never read, one of them invalid,
    which made every worker fail to import when the folder was handed on."""
    import os
    import subprocess
    import sys

    import xmorph.morphology as mm

    good, bad = tmp_path / "stiff.yaml", tmp_path / "broken.yaml"
    good.write_text("name: t_file_swimmer\nbase: light_swimmer\nmodify: {gear: 2.0}\n")
    bad.write_text("name: t_file_broken\nbase: no_such_body\n")
    xmorph.register_morphology(good)
    sources = mm.REGISTRY.user_sources()
    assert good.resolve() in sources and tmp_path.resolve() not in sources
    show = "import xmorph; print(xmorph.get_morphology('t_file_swimmer').base)"
    for paths, works in ((sources, True), ([tmp_path], False)):
        env = {**os.environ, mm.PATH_ENV_VAR: os.pathsep.join(str(p) for p in paths)}
        done = subprocess.run([sys.executable, "-c", show], env=env, capture_output=True, text=True)
        assert (done.returncode == 0) == works, done.stderr
        assert (done.stdout.strip() == "light_swimmer") if works else "broken.yaml" in done.stderr


def test_modifiers_compose_through_bases():
    xmorph.register_morphology(name="t_heavy", base="ant", modify={"density": 2.0})
    heavier = xmorph.register_morphology(name="t_heavier", base="t_heavy", modify={"density": 1.5})
    base = get_morphology("ant").compile()
    np.testing.assert_allclose(heavier.compile().body_mass, 3.0 * base.body_mass, rtol=1e-6)


def test_user_mjcf_body_runs_with_generic_env(tmp_path):
    (tmp_path / "sled.xml").write_text("""
<mujoco model="sled">
  <option timestep="0.01"/>
  <worldbody>
    <geom name="floor" type="plane" size="20 20 0.1"/>
    <body name="sled" pos="0 0 0.1">
      <joint name="x" type="slide" axis="1 0 0"/><joint name="y" type="slide" axis="0 1 0"/>
      <geom type="box" size="0.1 0.1 0.05" density="500"/>
    </body>
  </worldbody>
  <actuator><motor joint="x" gear="20" ctrlrange="-1 1"/><motor joint="y" gear="20" ctrlrange="-1 1"/></actuator>
</mujoco>""")
    (tmp_path / "sled.yaml").write_text("name: t_sled\nmjcf: sled.xml\nframe_skip: 2\nmaze: {cell_size: 1.0}\n")
    load_morphology_dir(tmp_path)
    env = xmorph.make_maze_env("t_sled", "umaze")
    obs, _ = env.reset(seed=1)
    assert obs["observation"].shape == (4,)  # qpos (2) + qvel (2)
    start = obs["achieved_goal"].copy()
    for _ in range(30):
        obs, *_ = env.step(np.array([1.0, 0.0]))
    assert obs["achieved_goal"][0] > start[0] + 0.05
    env.close()


@pytest.mark.parametrize("text, field", [
    ("name: t_bad\nbase: ant\nmodify: {density: -1}\n", "modify.density"),
    ("name: t_bad\nbase: ant\nmodify: {stretch: 2}\n", "modify.stretch"),
    ("name: t_bad\nbase: ant\nmodify: {length: {no_such_leg: 2}}\n", "modify.length.no_such_leg"),
    ("name: t_bad\nbase: ant\nframe_skip: zero\n", "frame_skip"),
    ("name: t_bad\nbase: ant\ncolour: red\n", "colour"),
    ("name: t_bad\nbase: nonexistent\n", "base"),
    ("name: t_bad\nmjcf: missing.xml\n", "mjcf"),
    ("description: no name\n", "name"),
])
def test_malformed_yaml_names_file_and_field(tmp_path, text, field):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(SpecError) as err:
        xmorph.register_morphology(path).compile()
    assert str(path) in str(err.value) and f"'{field}'" in str(err.value)


def test_invalid_yaml_syntax_names_file(tmp_path):
    path = tmp_path / "broken.yaml"
    path.write_text("name: [unclosed\n")
    with pytest.raises(XmorphError, match="broken.yaml"):
        xmorph.register_morphology(path)


def test_mjcf_that_does_not_compile_says_so(tmp_path):
    (tmp_path / "bad.xml").write_text('<mujoco><worldbody><body><geom type="capsule" size="0.1"/>'
                                      '<joint type="hinge" name="j" range="1 0" limited="true"/></body>'
                                      '</worldbody><actuator><motor joint="nope"/></actuator></mujoco>')
    morph = Morphology(name="t_broken", mjcf=str(tmp_path / "bad.xml"))
    with pytest.raises(MJCFCompileError, match="does not compile"):
        morph.compile()


def test_unknown_morphology_lists_known():
    with pytest.raises(XmorphError, match="registered morphologies: .*ant.*point"):
        get_morphology("octopus")


@pytest.mark.parametrize("factor", [float("inf"), float("nan"), 0.0, -1.0])
def test_a_modifier_factor_must_be_finite_and_positive(factor):
    from xmorph.errors import SpecError
    from xmorph.morphology import morphology_from_dict

    with pytest.raises(SpecError, match="'modify.gear': must be a finite positive number"):
        morphology_from_dict({"name": "t_bad_gear", "base": "ant", "modify": {"gear": factor}}, "<test>")


def test_a_modifier_of_a_part_the_body_lacks_lists_the_parts_it_has():
    from xmorph.errors import SpecError

    spec = {"name": "t_bad_leg", "base": "ant", "modify": {"length": {"front_leg_x": 1.3}}}
    with pytest.raises(SpecError, match=r"'modify.length.front_leg_x': no body named 'front_leg_x'; bodies: .*"
                                        r"front_left_leg"):
        xmorph.register_morphology(**spec)  # refused as it is registered, before any env is made


def test_the_rover_drives_and_turns_in_a_maze():
    """The shipped rover (its own MJCF, wheel-speed control): equal wheel targets drive it forward along its
    heading, opposite ones turn it on the spot; it stays on its wheels."""
    env = xmorph.make_maze_env("rover", "umaze")
    obs, _ = env.reset(seed=0)
    start = obs["achieved_goal"].copy()
    for _ in range(20):
        obs, _, terminated, _, _ = env.step(np.array([1.0, 1.0]))
    moved = obs["achieved_goal"] - start
    assert np.linalg.norm(moved) > 0.5 and not terminated and 0.03 < obs["observation"][0] < 0.1
    quat = obs["observation"][1:5].copy()
    here = obs["achieved_goal"].copy()
    for _ in range(10):
        obs, *_ = env.step(np.array([1.0, -1.0]))
    assert np.linalg.norm(obs["achieved_goal"] - here) < 0.2 and abs(np.dot(quat, obs["observation"][1:5])) < 0.95
    env.close()


def test_unobserved_joints_leave_the_observation():
    """The rover's observation holds neither its x, y (dropped as AntMaze drops them) nor its wheel angles
    (`unobserved_joints`): z and the quaternion, then all 8 velocities. A name that is no hinge is an error."""
    env = xmorph.make_maze_env("rover", "umaze")
    obs, _ = env.reset(seed=0)
    body = env.unwrapped.body_env
    assert obs["observation"].shape == (5 + body.model.nv,) and body.model.nq == 9
    np.testing.assert_allclose(obs["observation"][:5], body.data.qpos[2:7])
    env.close()
    with pytest.raises(XmorphError, match="'root' is not a hinge or slide joint"):
        BodyEnv(str(xmorph.get_morphology("rover").mjcf_path()), unobserved_joints=("root",))
