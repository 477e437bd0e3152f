"""An arena's geometry (:mod:`mkalpha_mj.world.arenas`) as MJCF elements of a scene (paper §4, §6).

Walls and prisms are geoms of the world body (prisms as convex trimesh meshes);
fixed and moving obstacles are mocap bodies, re-placed per episode without
recompiling; loose objects are free bodies. Collision bits: the floor and
loose objects share :data:`BIT_GROUND` with the robot's wheels and casters;
walls, obstacles and loose objects share :data:`BIT_OBSTACLE` with the bumper,
so walls never meet each other or the floor. :func:`add_scene_dressing` adds
the floor, lights, textures and the top camera.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from mkalpha_mj.mjcf.scene_runtime import quat_z
from mkalpha_mj.world.arena_geometry import ObstacleSpec, Prism
from mkalpha_mj.world.arenas import Arena

__all__ = ["BIT_GROUND", "BIT_OBSTACLE", "add_arena", "add_scene_dressing", "prism_mesh"]

BIT_GROUND = 1
BIT_OBSTACLE = 2


def add_scene_dressing(spec: mujoco.MjSpec, arena: Arena) -> None:
    spec.visual.headlight.ambient = [0.25, 0.25, 0.25]  # dimmer than MuJoCo's: the top view of
    spec.visual.headlight.diffuse = [0.35, 0.35, 0.35]  # the light floor saturated (docs/decisions.md D16)
    spec.add_texture(
        name="skybox",
        type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
        rgb1=[0.3, 0.5, 0.7],
        rgb2=[0.0, 0.0, 0.0],
        width=512,
        height=512,
    )
    spec.add_texture(
        name="grid",
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        rgb1=[0.82, 0.82, 0.8],
        rgb2=[0.74, 0.74, 0.72],
        width=300,
        height=300,
        mark=mujoco.mjtMark.mjMARK_EDGE,
        markrgb=[0.6, 0.6, 0.6],
    )
    floor_mat = spec.add_material(name="floor")
    floor_mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "grid"
    floor_mat.texrepeat = [10.0, 10.0]
    floor_mat.texuniform = True
    floor_mat.specular = 0.05  # no glare spot under the top camera
    spec.add_material(name="wall", rgba=[0.55, 0.45, 0.35, 1.0])
    spec.add_material(name="obstacle", rgba=[0.2, 0.5, 0.8, 1.0])
    spec.add_material(name="mover", rgba=[0.85, 0.6, 0.1, 1.0])
    spec.add_material(name="loose", rgba=[0.3, 0.7, 0.3, 1.0])
    xmin, ymin, xmax, ymax = arena.bounds
    cx, cy = (xmin + xmax) / 2, (ymin + ymax) / 2
    half = max(xmax - xmin, ymax - ymin) / 2 + 0.5
    spec.worldbody.add_geom(
        name="floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[half, half, 0.05],
        pos=[cx, cy, 0.0],
        material="floor",
        contype=BIT_GROUND,
        conaffinity=BIT_GROUND,
        condim=3,
        friction=[1.0, 0.005, 0.0001],
    )
    spec.worldbody.add_light(name="sun", pos=[cx, cy, 3.0], dir=[0.0, 0.0, -1.0], diffuse=[0.45, 0.45, 0.45])
    height = max(xmax - xmin, ymax - ymin) * 1.25
    spec.worldbody.add_camera(name="top", pos=[cx, cy, height], quat=[1.0, 0.0, 0.0, 0.0], fovy=50.0)


def add_arena(spec: mujoco.MjSpec, arena: Arena) -> None:
    wall = spec.add_default("wall", spec.default)
    wall.geom.type = mujoco.mjtGeom.mjGEOM_BOX
    wall.geom.contype = 0
    wall.geom.conaffinity = BIT_OBSTACLE
    wall.geom.condim = 3
    wall.geom.material = "wall"
    obstacle = spec.add_default("obstacle", spec.default)
    obstacle.geom.contype = 0
    obstacle.geom.conaffinity = BIT_OBSTACLE
    obstacle.geom.material = "obstacle"
    loose = spec.add_default("loose", spec.default)
    loose.geom.contype = BIT_GROUND | BIT_OBSTACLE
    loose.geom.conaffinity = BIT_GROUND | BIT_OBSTACLE
    loose.geom.condim = 3
    loose.geom.material = "loose"
    for w in arena.walls:
        spec.worldbody.add_geom(
            name=w.name,
            default=wall,
            size=[w.half_size[0], w.half_size[1], w.height / 2],
            pos=[w.center[0], w.center[1], w.height / 2],
            quat=quat_z(w.yaw),
        )
    for prism in arena.prisms:
        mesh = prism_mesh(prism)
        spec.add_mesh(
            name=f"{prism.name}_mesh",
            uservert=mesh.vertices.ravel().tolist(),
            userface=mesh.faces.ravel().tolist(),
        )
        spec.worldbody.add_geom(
            name=prism.name,
            default=wall,
            type=mujoco.mjtGeom.mjGEOM_MESH,
            meshname=f"{prism.name}_mesh",
        )
    for obs in arena.obstacles:
        _add_obstacle(spec, obs)


def prism_mesh(prism: Prism) -> Any:
    """The prism as a watertight ``trimesh.Trimesh`` (convex hull of its corners)."""
    import trimesh

    base = np.array([[x, y, 0.0] for x, y in prism.vertices])
    top = base + np.array([0.0, 0.0, prism.height])
    return trimesh.convex.convex_hull(np.vstack([base, top]))


def _add_obstacle(spec: mujoco.MjSpec, obs: ObstacleSpec) -> None:
    geom_type = mujoco.mjtGeom.mjGEOM_CYLINDER if obs.shape == "cylinder" else mujoco.mjtGeom.mjGEOM_BOX
    size = (
        [obs.size[0], obs.height / 2, 0.0]
        if obs.shape == "cylinder"
        else [obs.size[0], obs.size[1], obs.height / 2]
    )
    if obs.motion == "loose":
        body = spec.worldbody.add_body(name=obs.name, pos=[0.0, 0.0, obs.height / 2])
        body.add_freejoint(name=f"{obs.name}_joint")
        body.add_geom(
            name=f"{obs.name}_geom",
            default=spec.find_default("loose"),
            type=geom_type,
            size=size,
            mass=obs.mass,
        )
    else:
        body = spec.worldbody.add_body(name=obs.name, pos=[0.0, 0.0, obs.height / 2], mocap=True)
        body.add_geom(
            name=f"{obs.name}_geom",
            default=spec.find_default("obstacle"),
            type=geom_type,
            size=size,
            material="mover" if obs.motion == "moving" else "obstacle",
        )
