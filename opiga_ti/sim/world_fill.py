"""Writing a prepared batch's world for step 0: its parameter tables (`fill_params`)
and every robot, object and layout field (`reset_world`)."""

from __future__ import annotations

import math

import numpy as np

from .. import kernels
from ..config.sim import COLLISION_SENSING, SimConfig
from ..core.detection import DETECTIONS
from ..core.errors import ConfigError
from ..core.rng import S_START_HEADING, uniform
from ..core.values import steps
from ..world.grids import HOME_DIRECT, HOME_STEPS
from ..world.layouts import Layout
from .batch import Batch
from .scene import CLEAR_CAP_M, Scene, object_candidates, scan_reach_m

codes = kernels.codes
_COMPASS = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])  # headings 0..270 deg


def fill_params(world, config: SimConfig, layout: Layout, scene: Scene, controller,
                 features) -> None:  # fmt: skip
    """The world's parameter tables (kernels.codes FP_*, IP_*): the robot's, the arena's,
    the CRW's (shared by the controllers that walk), the features', then the
    controller's own."""
    r = config.robot
    dt = config.dt_s
    fp = np.zeros(codes.N_FP, dtype=np.float32)
    fp[codes.FP_DT] = dt
    fp[codes.FP_RADIUS] = r.radius_m
    fp[codes.FP_SENSOR_RANGE] = r.sensor_range_m
    fp[codes.FP_AVOID_DIST] = r.avoid_distance_m
    fp[codes.FP_COLLISION_DIST] = r.collision_distance_m
    fp[codes.FP_CONTACT_RELEASE] = r.contact_release_m
    fp[codes.FP_CAMERA_RANGE] = r.camera_range_m
    fp[codes.FP_CAMERA_COS] = math.cos(math.radians(r.camera_half_angle_deg))
    fp[codes.FP_CAMERA_SIN] = math.sin(math.radians(r.camera_half_angle_deg))
    # A probability per second as a probability per step: 1 stays exactly 1 (always).
    fp[codes.FP_RECOGNISE] = 1.0 - (1.0 - r.recognition_per_s) ** dt
    fp[codes.FP_RECOGNISE_SIGHTING] = r.recognition_per_sighting
    fp[codes.FP_RECOGNISE_VIEWPOINT] = r.recognition_per_viewpoint
    fp[codes.FP_VIEW_CELL_INV] = 1.0 / r.view_cell_m
    fp[codes.FP_LEG_TOL] = r.top_speed_mps * dt
    fp[codes.FP_PICKUP_DIST] = r.radius_m + layout.object_radius_m
    fp[codes.FP_LED_RANGE] = 2 * r.radius_m + r.led_extra_m
    fp[codes.FP_PAIR_REACH] = r.interaction_reach_m
    fp[codes.FP_CELL] = config.grid_cell_m
    fp[codes.FP_INV_CELL] = 1.0 / config.grid_cell_m
    fp[codes.FP_CRW_AHEAD] = config.crw.p_ahead
    fp[codes.FP_SIDE] = layout.side_m
    fp[codes.FP_CAND_INV] = codes.CAND_CELLS / layout.side_m
    ip = np.zeros(codes.N_IP, dtype=np.int32)
    ip[codes.IP_CRW_EVERY] = steps(config.crw.interval_s, dt)
    ip[codes.IP_AVOID_HOLD] = int(round(r.avoid_hold_s / dt))
    # LED encounters: robots count them whatever the controller; OPI-GA can turn them off.
    ip[codes.IP_ENCOUNTERS_ON] = int(config.opiga.encounters)
    ip[codes.IP_COMPASS] = int(r.headings == "compass4")
    ip[codes.IP_DETECTION] = DETECTIONS.index(r.detection)
    ip[codes.IP_VIEW_SHARED] = int(r.viewpoint_outcome == "shared")
    ip[codes.IP_DWELL_STEPS] = int(round(r.recognition_dwell_s / dt))
    ip[codes.IP_COLLISION_STOP] = int(round(r.collision_stop_s / dt))
    ip[codes.IP_COLLISION_SENSE] = COLLISION_SENSING.index(r.collision_sensing)
    if r.detection == "dwell" and max(config.n_steps, world.capacity[2]) >= 2**24:
        # kernels/world.py `sight` holds the tracked object and its step exactly in f32
        raise ConfigError("robot.detection 'dwell' needs runs under 2**24 steps and objects")
    ip[codes.IP_GRID_N] = scene.grid_n
    ip[codes.IP_NAV_N] = scene.nav_n
    fp[codes.FP_NAV_CELL_INV] = 1.0 / scene.nav_cell_m
    fp[codes.FP_NAV_CELL] = scene.nav_cell_m
    fp[codes.FP_CLEAR_CAP] = CLEAR_CAP_M
    if scene.spatial:
        ip[codes.IP_RECT_BINS] = scene.rects.bins
        fp[codes.FP_RECT_BIN_INV] = 1.0 / scene.rects.bin_m
        ip[codes.IP_OBJ_BINS] = scene.objects.bins
        fp[codes.FP_OBJ_BIN_INV] = 1.0 / scene.objects.bin_m
        ip[codes.IP_ROBOT_BINS] = scene.robot_bins
        fp[codes.FP_ROBOT_BIN_INV] = 1.0 / scene.robot_cell_m
    for feature in features:
        feature.write_params(fp, ip)
    controller.write_params(fp, ip, layout)
    world.write("fp", fp)
    world.write("ip", ip)


def _write_grid_statics(world, scene: Scene, layouts, config) -> None:
    """A grid world's clearance grids and object-candidate cells, per layout."""
    clr = np.full(world.clr.shape, -1.0, dtype=np.float32)
    for k, c in enumerate(scene.clr):
        clr[k, : c.shape[0], : c.shape[1]] = c
    world.write("clr", clr)
    cand = np.zeros(world.obj_cand.shape, dtype=np.uint32)
    reach = scan_reach_m(config, layouts[0])
    for k, layout in enumerate(layouts):
        cand[k] = object_candidates(layout, reach, cand.shape[-1])
    world.write("obj_cand", cand)


def reset_world(world, batch: Batch, layouts, scene: Scene, config) -> None:
    """Write every robot, object and layout field for step 0."""
    T, N = batch.shape  # noqa: N806
    cap_t, cap_n, cap_o, cap_l = world.capacity[:4]
    obj = np.zeros((cap_l, cap_o, 2), dtype=np.float32)
    n_obj = np.zeros(cap_l, dtype=np.int32)
    has_buildings = np.zeros(cap_l, dtype=np.int32)
    if scene.spatial:
        nav = np.full(world.nav_code.shape, HOME_DIRECT, dtype=np.uint8)
    else:
        nav = np.zeros(world.nav.shape + (2,), dtype=np.float32)
    for k, layout in enumerate(layouts):
        obj[k, : len(layout.objects)] = layout.objects
        n_obj[k] = len(layout.objects)
        has_buildings[k] = int(len(layout.buildings) > 0)
        g = scene.nav[k].shape[0]
        nav[k, :g, :g] = scene.nav[k]
    world.write("n_obj", n_obj)
    world.write("has_buildings", has_buildings)
    for feature in batch.features:
        feature.reset(world, batch)
    world.write("nav_code" if scene.spatial else "nav", nav)
    world.write("home_steps", HOME_STEPS)
    if not scene.spatial:
        _write_grid_statics(world, scene, layouts, config)
    else:
        rect = np.zeros(world.rect.shape + (4,), dtype=np.float32)
        for k, layout in enumerate(layouts):
            rect[k, : len(layout.buildings)] = layout.buildings
        world.write("rect", rect)
        counts = np.zeros(world.rect_bin_n.shape, dtype=np.int32)
        items = np.zeros(world.rect_bin.shape, dtype=np.int32)
        n_lay, bins, _, per_bin = scene.rects.items.shape  # a borrowed world may hold more
        counts[:n_lay, :bins, :bins] = scene.rects.counts
        items[:n_lay, :bins, :bins, :per_bin] = scene.rects.items
        world.write("rect_bin_n", counts)
        world.write("rect_bin", items)
        index = scene.objects
        start = np.zeros(world.obj_start.shape, dtype=np.int32)
        start[: len(layouts), : index.start.shape[1]] = index.start
        world.write("obj_start", start)
        order = np.tile(np.arange(cap_o), (cap_l, 1))  # kernel object k of layout l: order[l, k]
        for k, layout in enumerate(layouts):
            order[k, : len(layout.objects)] = index.order[k, : len(layout.objects)]
        obj = obj[np.arange(cap_l)[:, None], order]
        batch.object_order = order[batch.layout_index]
        world.fill("cell_count", 0)
    world.write("obj", obj)

    layout_of = np.zeros(cap_t, dtype=np.int32)
    layout_of[:T] = batch.layout_index
    world.write("layout_of", layout_of)
    world.write("n_left", n_obj[layout_of])
    seeds = np.zeros(cap_t, dtype=np.uint32)
    seeds[:T] = batch.seeds
    world.write("tseed", seeds)
    world.reset_fields()

    pos = np.zeros((cap_t, cap_n, 2), dtype=np.float32)
    for t in range(T):
        pos[t, :N] = scene.starts[layout_of[t]]
    world.write("pos", pos)
    world.write("pos_prev", pos)
    u = uniform(batch.seeds[:, None], np.arange(N)[None, :], 0, S_START_HEADING)
    dirv = np.zeros((cap_t, cap_n, 2), dtype=np.float32)
    if config.robot.headings == "compass4":  # the kernels' _func_compass_angle, in numpy
        dirv[:T, :N] = _COMPASS[np.floor(4 * u).astype(np.int64)]
    else:
        dirv[:T, :N] = np.stack([np.cos(2 * np.pi * u), np.sin(2 * np.pi * u)], axis=-1)
    dirv[T:, :, 0] = 1.0
    dirv[:, N:, 0] = 1.0
    world.write("dirv", dirv)
    rid = np.zeros(world.rid.shape, dtype=np.int32)
    rid[:] = np.arange(cap_n)[None, :]
    world.write("rid", rid)
