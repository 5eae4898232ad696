"""The viser server of the 3D view and its scene: the only module that imports viser. Does network I/O (an HTTP +
websocket server on ``host:port``, loopback by default).

The scene (world frame ``{W}`` = the robot base, z up, metres; geometry from :mod:`control.view.scene`):

* ``/robot/link{i}``: the UR10e's links as orange rods between joint origins; ``/robot/tcp`` the actual flange frame;
* ``/model_tcp``: the controller's commanded pose (model pose) as a smaller frame beside it;
* ``/mockup``: the mock-up's box (green) at its CoM, turned to its principal axes, with ``/mockup/axes``;
* ``/workspace``: the workspace box (teal edges); ``/path``: the emulated body's path coloured by speed (blue → red);
* ``/force``, ``/torque``: the filtered force (red, 1 cm/N) and torque (purple, 0.2 m/(N·m)) at the CoM, shown only
  while the force channel is confirmed.

The colours are distinct hues so that a screenshot shows which object is where (the browser test counts them).
"""

from __future__ import annotations

import ipaddress
import threading
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from control.errors import ViewUnavailable
from control.payload import InertialParams
from control.view import DEFAULT_PORT
from control.view.scene import (
    ArmGeometry,
    arm_rods,
    arrow,
    box_edges,
    mockup_pose,
    mockup_shape,
    path_segments,
    pose_matrix,
    quaternion_wxyz,
    speed_colours,
)

ROBOT_COLOUR = (235, 140, 20)
MOCKUP_COLOUR = (40, 190, 90)
WORKSPACE_COLOUR = (0, 160, 170)
FORCE_COLOUR = (230, 30, 30)
TORQUE_COLOUR = (150, 40, 220)
LINK_WIDTH_M = 0.09
FORCE_SCALE_M_PER_N = 0.01
TORQUE_SCALE_M_PER_NM = 0.2
PATH_SPEED_MAX_M_S = 0.15
"""Speed shown as full red on the path (m/s); the coasts of the scenarios run at 60–120 mm/s."""


def check_view_address(host: str, allow_remote: bool) -> str:
    """``host`` as an IP address to serve the view on; anything but loopback needs ``allow_remote``."""
    addr = "127.0.0.1" if host == "localhost" else host
    try:
        ip = ipaddress.ip_address(addr)
    except ValueError:
        raise ViewUnavailable(f"--view-host {host!r} is not an IP address (give 127.0.0.1 or another numeric "
                              "address)") from None
    if not ip.is_loopback and not allow_remote:
        raise ViewUnavailable(f"refusing to serve the view on {host}, which is not a loopback address: anyone on "
                              "that network could watch the robot (pass --view-allow-remote if you mean it)")
    return addr


class ViewServer:
    """A viser server showing the UR10e, the mock-up and the workspace box; the callers move them."""

    def __init__(self, payload: InertialParams, workspace_min: ArrayLike, workspace_max: ArrayLike,
                 host: str = "127.0.0.1", port: int = DEFAULT_PORT, allow_remote: bool = False,
                 title: str = "ur-floating") -> None:
        import viser

        addr = check_view_address(host, allow_remote)
        self.server = viser.ViserServer(host=addr, port=port, label=title, verbose=False)
        self.host = addr
        self.port = int(self.server.get_port())
        self.arm = ArmGeometry()
        self.shape = mockup_shape(payload)
        scene = self.server.scene
        scene.set_up_direction("+z")
        scene.add_grid("/ground", width=3.0, height=3.0, cell_size=0.1, section_size=0.5)
        lo, hi = np.asarray(workspace_min, dtype=float), np.asarray(workspace_max, dtype=float)
        scene.add_line_segments("/workspace", box_edges(lo, hi), WORKSPACE_COLOUR, thickness=3.0,
                                                        thickness_units="screen")
        self.links = [scene.add_box(f"/robot/link{i}", ROBOT_COLOUR, (LINK_WIDTH_M, LINK_WIDTH_M, 0.01))
                      for i in range(6)]
        self.tcp = scene.add_frame("/robot/tcp", axes_length=0.12, axes_radius=0.006)
        self.model_tcp = scene.add_frame("/model_tcp", axes_length=0.08, axes_radius=0.004,
                                         origin_color=(60, 60, 60))
        self.mockup = scene.add_box("/mockup", MOCKUP_COLOUR, tuple(self.shape.dimensions), opacity=0.8)
        scene.add_frame("/mockup/axes", axes_length=float(np.max(self.shape.dimensions)) * 0.8,
                        axes_radius=0.004)
        self.path: Any = None
        self.force: Any = None
        self.torque: Any = None
        self.extra: dict[str, Any] = {}
        centre = 0.5 * (lo + hi)
        self.server.initial_camera.position = tuple(centre + np.array([1.4, -1.9, 0.9]))
        self.server.initial_camera.look_at = tuple(centre + np.array([0.25, 0.0, -0.2]))
        self.gui = self.server.gui
        self._seen = threading.Event()
        self.server.on_client_connect(lambda client: client.camera.on_update(lambda _cam: self._seen.set()))

    @property
    def url(self) -> str:
        return f"http://{self.host}:{self.port}"

    # ------------------------------------------------------------------------------------------- scene updates

    def show_robot(self, q: ArrayLike, tcp_pose: ArrayLike) -> None:
        """The arm at joints ``q`` (rad), the flange frame and the mock-up at ``tcp_pose`` (actual flange pose)."""
        for handle, rod in zip(self.links, arm_rods(self.arm.points(q))):
            handle.position = rod.centre
            handle.wxyz = rod.wxyz
            handle.dimensions = (LINK_WIDTH_M, LINK_WIDTH_M, max(rod.length, 0.01))
        rot, pos = pose_matrix(tcp_pose)
        self.tcp.position, self.tcp.wxyz = pos, quaternion_wxyz(rot)
        centre, wxyz = mockup_pose(self.shape, tcp_pose)
        self.mockup.position, self.mockup.wxyz = centre, wxyz

    def mockup_centre(self) -> np.ndarray:
        """Where the mock-up box is in the scene now (m, ``{W}``)."""
        return np.asarray(self.mockup.position, dtype=float)

    def show_model_pose(self, pose: ArrayLike | None) -> None:
        """The controller's commanded pose; ``None`` hides it."""
        if pose is None or not np.all(np.isfinite(np.asarray(pose, dtype=float))):
            self.model_tcp.visible = False
            return
        rot, pos = pose_matrix(pose)
        self.model_tcp.position, self.model_tcp.wxyz = pos, quaternion_wxyz(rot)
        self.model_tcp.visible = True

    def show_path(self, points: ArrayLike, speeds: ArrayLike, name: str = "/path") -> None:
        """A polyline (N, 3) coloured by the speed (N,) at its points (m/s); fewer than 2 points hide it."""
        p = np.asarray(points, dtype=float)
        handle = self.extra.get(name)
        if len(p) < 2:
            if handle is not None:
                handle.visible = False
            return
        segs = path_segments(p)
        col = speed_colours(np.asarray(speeds, dtype=float)[1:], PATH_SPEED_MAX_M_S)
        colours = (np.repeat(col[:, None, :], 2, axis=1) * 255).astype(np.uint8)
        if handle is None:
            self.extra[name] = self.server.scene.add_line_segments(name, segs, colours, thickness=3.0,
                                                                   thickness_units="screen")
        else:
            handle.points, handle.colors, handle.visible = segs.astype(np.float32), colours, True

    def show_line(self, name: str, points: ArrayLike, colour: tuple[int, int, int], width: float = 2.0) -> None:
        """A fixed-colour polyline (N, 3) under ``name`` (created on first use)."""
        segs = path_segments(np.asarray(points, dtype=float))
        if len(segs) == 0:
            return
        handle = self.extra.get(name)
        if handle is None:
            self.extra[name] = self.server.scene.add_line_segments(name, segs, colour, thickness=width,
                                                                         thickness_units="screen")
        else:
            handle.points = segs.astype(np.float32)

    def show_wrench(self, tcp_pose: ArrayLike, wrench: ArrayLike | None) -> None:
        """The force and torque arrows at the mock-up's CoM; ``None`` hides them (channel not confirmed)."""
        visible = wrench is not None and bool(np.all(np.isfinite(np.asarray(wrench, dtype=float))))
        if not visible:
            for h in (self.force, self.torque):
                if h is not None:
                    h.visible = False
            return
        w = np.asarray(wrench, dtype=float)
        centre, _ = mockup_pose(self.shape, tcp_pose)
        f_seg, t_seg = arrow(centre, w[:3], FORCE_SCALE_M_PER_N), arrow(centre, w[3:], TORQUE_SCALE_M_PER_NM)
        if self.force is None:
            add = self.server.scene.add_line_segments
            self.force = add("/force", f_seg, FORCE_COLOUR, thickness=6.0, thickness_units="screen")
            self.torque = add("/torque", t_seg, TORQUE_COLOUR, thickness=6.0, thickness_units="screen")
        else:
            self.force.points, self.torque.points = f_seg.astype(np.float32), t_seg.astype(np.float32)
        self.force.visible = self.torque.visible = True

    def wait_for_browser(self, seconds: float) -> bool:
        """Wait up to ``seconds`` until a browser has drawn the scene (its camera reported back); True if one has."""
        return self._seen.wait(seconds)

    def clients(self) -> int:
        """Browsers connected now."""
        return len(self.server.get_clients())

    def stop(self) -> None:
        self.server.stop()
