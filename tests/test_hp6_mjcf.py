"""The generic MuJoCo model of the HP6 (dmpmanifold.robots.hp6_mjcf): chain, inertias, servos, hooks."""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys

import numpy as np
import pytest

from dmpmanifold.errors import ValidationError
from dmpmanifold.robots.hp6 import DEFAULT_HP6, HP6, forward_kinematics
from dmpmanifold.robots.hp6_mjcf import (
    DEFAULT_GAINS,
    LINK_MASSES_KG,
    MJCF_JOINT_NAMES,
    FlangeTool,
    MjcfScene,
    arm_chain_xml,
    hp6_cell_mjcf,
    link_inertial,
    rotation_to_quat,
    tool_sites_xml,
)

os.environ.setdefault("MUJOCO_GL", "egl")


def test_link_inertial_is_the_parallel_axis_sum() -> None:
    # two equal point-like cylinders 1 m apart: I about the common centre = 2 m (0.5)^2 across the line
    seg = (((0.0, 0.0, -0.5), (0.0, 0.0, -0.5 + 1e-6), 1e-6, 1.0), ((0.0, 0.0, 0.5), (0.0, 0.0, 0.5 + 1e-6), 1e-6, 1.0))
    mass, com, inertia = link_inertial(seg)
    assert mass == 2.0
    np.testing.assert_allclose(com, (0.0, 0.0, 1e-6 / 2), atol=1e-12)
    np.testing.assert_allclose(np.diag(inertia), (0.5, 0.5, 0.0), atol=1e-9)
    assert sum(LINK_MASSES_KG.values()) == pytest.approx(90.5)


def test_rotation_to_quat_round_trips() -> None:
    rng = np.random.default_rng(3)
    for _ in range(50):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        w, x, y, z = q
        r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                      [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                      [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
        np.testing.assert_allclose(rotation_to_quat(r), q if w >= 0 else -q, atol=1e-12)


def test_bad_hooks_are_refused() -> None:
    with pytest.raises(ValidationError, match="tool"):
        hp6_cell_mjcf(tool="holder")  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="scene"):
        hp6_cell_mjcf(scene={"world_xml": ()})  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="timestep_s"):
        hp6_cell_mjcf(timestep_s=0.0)
    with pytest.raises(ValidationError, match="arm"):
        hp6_cell_mjcf(arm="hp6")  # type: ignore[arg-type]


def test_only_none_means_the_default_gains() -> None:
    # arm_chain_xml took ``gains or DEFAULT_GAINS``: 0 and "" built the default servos
    for bad, name in ((0, "int"), ("", "str"), ([1.0] * 6, "list")):
        with pytest.raises(ValidationError, match=f"^gains must be a ServoGains, got {name}$"):
            arm_chain_xml(gains=bad)  # type: ignore[arg-type]
        with pytest.raises(ValidationError, match=f"^gains must be a ServoGains, got {name}$"):
            hp6_cell_mjcf(gains=bad)  # type: ignore[arg-type]
    assert arm_chain_xml(gains=None) == arm_chain_xml(gains=DEFAULT_GAINS) == arm_chain_xml()


def test_the_throwing_cell_is_built_from_the_generic_arm_unchanged() -> None:
    from dmpmanifold.tasks.throw.engine.mjcf import holder_tool, hp6_mjcf

    bodies, actuators = arm_chain_xml(DEFAULT_HP6, DEFAULT_GAINS, holder_tool(DEFAULT_HP6))
    text = hp6_mjcf()
    assert bodies in text and actuators in text
    # the throw's MJCF text, byte for byte as before the arm moved to robots/ (update deliberately)
    assert hashlib.sha256(text.encode()).hexdigest() == "4a5fb91e0cd18693e7aca0255cfe2a590dc37358c138b139b0db4f7fdf92656b"
    bare = hp6_mjcf(with_camera=False, mat=False)
    assert hashlib.sha256(bare.encode()).hexdigest() == "bc6f17a9811e4689ebdba26648be0251faaeb4dd565cee461f57cea67958781c"


@pytest.mark.parametrize("arm", [DEFAULT_HP6, HP6(a1=0.16, a2=0.6, a3=0.14, d4=-0.6, d6=-0.1, base_height=0.5, tool_offset=0.1)],
                         ids=["hp6", "modified"])
def test_generic_model_compiles_and_its_kinematics_equal_the_arm_model(arm: HP6) -> None:
    mujoco = pytest.importorskip("mujoco")
    scene = MjcfScene(model_name="bare", floor_xml=('<geom name="floor" type="plane" size="2 2 0.1"/>',))
    model = mujoco.MjModel.from_xml_string(hp6_cell_mjcf(arm, scene=scene))
    assert (model.nq, model.nv, model.nu) == (6, 6, 12)
    assert [model.joint(i).name for i in range(6)] == list(MJCF_JOINT_NAMES)
    np.testing.assert_allclose(model.jnt_range[:, 0], arm.dh_lower_limits, atol=1e-9)
    np.testing.assert_allclose(model.actuator_gainprm[:6, 0], DEFAULT_GAINS.kp, rtol=1e-9)
    data = mujoco.MjData(model)
    tool = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "tool")
    q = np.random.default_rng(5).uniform(arm.dh_lower_limits, arm.dh_upper_limits, size=(100, 6))  # (100, 6)
    fk = forward_kinematics(q, arm=arm)
    for i in range(len(q)):
        data.qpos[:] = q[i]
        mujoco.mj_kinematics(model, data)
        np.testing.assert_allclose(data.site_xpos[tool], fk[i, :3, 3], atol=1e-9, rtol=0)
        np.testing.assert_allclose(data.site_xmat[tool].reshape(3, 3), fk[i, :3, :3], atol=1e-9, rtol=0)


def test_a_tool_with_mass_adds_it_to_the_flange() -> None:
    mujoco = pytest.importorskip("mujoco")
    tool = FlangeTool(name="rod", inertial_segments=(((0.0, 0.0, 0.0), (0.0, 0.0, 0.06), 0.01, 0.5),),
                      xml=tuple(tool_sites_xml(DEFAULT_HP6.tool_offset)))
    model = mujoco.MjModel.from_xml_string(hp6_cell_mjcf(tool=tool))
    assert model.body("rod").mass[0] == pytest.approx(0.5)
    np.testing.assert_allclose(model.body("rod").ipos, (0.0, 0.0, 0.03), atol=1e-12)


def test_the_generic_model_imports_no_task_and_no_mujoco() -> None:
    code = ("import sys, dmpmanifold.robots.hp6_mjcf; "
            "bad = [n for n in sys.modules if n.startswith('dmpmanifold.tasks') or n == 'mujoco']; assert not bad, bad")
    subprocess.run([sys.executable, "-c", code], check=True)
