"""One browser's scene: the animated mechanism, floor, CoM, soles and support polygon,
with a timeline slider, play/pause and speed in viser's control panel."""

from __future__ import annotations

import threading

import numpy as np
import viser

from console.preview.mechanism import GROUPS, MechanismFrames

# group -> (RGB colour, thickness [m])
_STYLE: dict[str, tuple[tuple[int, int, int], float]] = {
    "links": ((55, 65, 81), 0.022),
    "spine": ((37, 99, 235), 0.010),
    "parallel": ((234, 120, 20), 0.006),
    "knee": ((22, 150, 90), 0.008),
}
_IN_CONTACT = (22, 163, 74)
_IN_AIR = (160, 160, 160)
_SPEEDS = {"0.25x": 0.25, "0.5x": 0.5, "1x": 1.0, "2x": 2.0}
_FLOOR_Z_M = 0.002  # drawings on the floor sit just above the grid
PANEL_WIDTH_PX = 230  # the docked control panel: slider, play, speed


def _loop(points_xy: np.ndarray, z: float) -> np.ndarray:
    """Closed polygon (P, 2) as P segments (P, 2, 3) at height ``z`` [m]."""
    ring = np.column_stack([points_xy, np.full(len(points_xy), z)])
    return np.stack([ring, np.roll(ring, -1, axis=0)], axis=1)


class PreviewScene:
    """The scene of one viser client; ``advance`` moves the playback on by wall time."""

    def __init__(self, client: viser.ClientHandle, frames: MechanismFrames, title: str) -> None:
        self.client = client
        self.frames = frames
        self.playing = False
        self.speed = 1.0
        self.time_s = 0.0
        self._lock = threading.Lock()
        self._build_scene()
        self._build_controls(title)
        self._show(0)

    # -- construction -------------------------------------------------------------------
    def _build_scene(self) -> None:
        scene, f = self.client.scene, self.frames
        scene.set_up_direction("+z")
        scene.add_grid("/floor", width=3.0, height=3.0, cell_size=0.1, position=(0.3, 0.0, 0.0))
        self._segments = {
            group: scene.add_line_segments(
                f"/exo/{group}", f.segments[group][0], _STYLE[group][0], thickness=_STYLE[group][1]
            )
            for group in GROUPS
        }
        self._joints = scene.add_point_cloud(
            "/exo/joints", f.joints[0], (30, 30, 30), point_size=0.014, point_shape="circle"
        )
        self._cuts = scene.add_point_cloud(
            "/exo/cut_joints", f.cuts[0], (220, 38, 38), point_size=0.02, point_shape="circle"
        )
        self._com = scene.add_icosphere("/com/point", radius=0.03, color=(168, 35, 200))
        self._com_floor = scene.add_icosphere(
            "/com/floor", radius=0.025, color=(168, 35, 200), scale=(1.0, 1.0, 0.15)
        )
        self._com_line = scene.add_line_segments(
            "/com/plumb", np.zeros((1, 2, 3)), (168, 35, 200), thickness=0.004
        )
        self._support = scene.add_line_segments(
            "/support/polygon", np.zeros((1, 2, 3)), _IN_CONTACT, thickness=0.008
        )
        self._soles = [
            scene.add_line_segments(
                f"/support/{name}", np.zeros((4, 2, 3)), _IN_AIR, thickness=0.01
            )
            for name in f.sole_frames
        ]
        self.client.camera.position = (1.35, -1.25, 1.05)
        self.client.camera.look_at = (0.0, 0.0, 0.5)

    def _build_controls(self, title: str) -> None:
        gui, f = self.client.gui, self.frames
        gui.configure_theme(control_width="small", show_logo=False, show_share_button=False)
        # Docked at the right edge, the panel sits beside the 3D view instead of over it,
        # so the whole mechanism stays visible; the therapist can still minimize it.
        gui.main_panel.dock_right()
        gui.main_panel.set_width(PANEL_WIDTH_PX)
        gui.add_markdown(f"**{title}**")
        step = float(f.time_s[1] - f.time_s[0]) if f.nodes > 1 else 1.0
        self._slider = gui.add_slider(
            "Time [s]", min=0.0, max=float(f.time_s[-1]), step=step, initial_value=0.0
        )
        self._play = gui.add_button("Play", icon=viser.Icon.PLAYER_PLAY)
        self._speed = gui.add_button_group("Speed", options=tuple(_SPEEDS))
        self._speed_label = gui.add_markdown("Speed: 1x")
        self._status = gui.add_markdown("")
        self._slider.on_update(lambda _event: self._on_slider())
        self._play.on_click(lambda _event: self.toggle())
        self._speed.on_click(lambda _event: self._set_speed(self._speed.value))

    # -- interaction --------------------------------------------------------------------
    def toggle(self) -> None:
        """Play from the current time (from the start when at the end), or pause."""
        with self._lock:
            self.playing = not self.playing
            if self.playing and self.time_s >= self.frames.time_s[-1]:
                self.time_s = 0.0
        self._play.label = "Pause" if self.playing else "Play"
        self._play.icon = viser.Icon.PLAYER_PAUSE if self.playing else viser.Icon.PLAYER_PLAY

    def _set_speed(self, label: str) -> None:
        self.speed = _SPEEDS[label]
        self._speed_label.content = f"Speed: {label}"

    def advance(self, elapsed_s: float) -> None:
        """Move the playback on by ``elapsed_s`` [s] of wall time (the ticker calls this)."""
        with self._lock:
            if not self.playing:
                return
            self.time_s = min(self.time_s + elapsed_s * self.speed, float(self.frames.time_s[-1]))
            finished = self.time_s >= self.frames.time_s[-1]
        self._slider.value = round(self.time_s / self._slider.step) * self._slider.step
        if finished:
            self.toggle()

    def _on_slider(self) -> None:
        index = int(np.abs(self.frames.time_s - self._slider.value).argmin())
        with self._lock:
            if not self.playing:
                self.time_s = float(self.frames.time_s[index])
        self._show(index)

    def _show(self, k: int) -> None:
        """Put the scene at node ``k``."""
        f = self.frames
        with self.client.atomic():
            for group, handle in self._segments.items():
                handle.points = f.segments[group][k].astype(np.float32)
            self._joints.points = f.joints[k].astype(np.float32)
            self._cuts.points = f.cuts[k].astype(np.float32)
            com = f.com[k]
            self._com.position = tuple(com)
            self._com_floor.position = (com[0], com[1], _FLOOR_Z_M)
            self._com_line.points = np.array([[com, (com[0], com[1], _FLOOR_Z_M)]], np.float32)
            polygon = f.support[k]
            self._support.visible = len(polygon) >= 3
            if len(polygon) >= 3:
                self._support.points = _loop(polygon, _FLOOR_Z_M).astype(np.float32)
            for i, handle in enumerate(self._soles):
                sole = _loop(f.soles[k, i, :, :2], float(f.soles[k, i, 0, 2]) + _FLOOR_Z_M)
                handle.points = sole.astype(np.float32)
                colour = _IN_CONTACT if f.in_contact[k, i] else _IN_AIR
                handle.colors = np.array(colour, dtype=np.uint8)
        self._status.content = self._status_text(k)

    def _status_text(self, k: int) -> str:
        f = self.frames
        contact = ", ".join(
            f"{name.replace('_', ' ')}: {'on the floor' if f.in_contact[k, i] else 'in the air'}"
            for i, name in enumerate(f.sole_frames)
        )
        return (
            f"Phase **{f.phases[k]}** · {contact}  \n"
            f"Loop closures: largest gap {f.closure_gap_m[k]:.1e} m  \n"
            "Purple: centre of mass and its floor projection; green: support polygon."
        )
