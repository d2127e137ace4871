"""The preview process's viser server: one scene per connected browser.

Bound to loopback; the API is its only client. A client connects at ``/scene/<token>``
(the token the API handed over, :mod:`console.preview.spool`); the connect callback takes
that scene, resolves the trajectory through the hybrid model and builds the client's own
scene (viser's per-client ``client.scene`` and ``client.gui``), so two browsers never see
each other's. One ticker thread advances every playing scene; a disconnect drops the scene.
"""

from __future__ import annotations

import threading
import time
from pathlib import Path

import viser

from console.preview import spool
from console.preview.errors import PreviewError, SceneNotFound
from console.preview.mechanism import MechanismFrames, mechanism_frames
from console.preview.scene import PreviewScene
from solver.hybrid import SHARED_MODEL_LOCK, HybridModelError, shared_hybrid_model
from solver.model import build_model
from solver.model.errors import ModelError
from solver.model.wearer import Wearer
from solver.trajectory import from_bytes

TICK_S = 1 / 30
SCENE_PATH_PREFIX = "/scene/"


def request_path(server: viser.ViserServer, client_id: int) -> str:
    """The URL path the client's websocket was opened at.

    viser 1.x keeps the live connection (a ``websockets`` ServerConnection, whose
    ``request.path`` this is) by client id; it has no public accessor, so this one reaches in
    and fails loudly if a viser release moves it.
    """
    connection = server._websock_server._live_connections.get(client_id)
    request = getattr(connection, "request", None)
    if request is None:
        raise PreviewError(f"viser client {client_id} has no websocket request to read")
    return request.path


class PreviewServer:
    """The viser server and the scenes of its connected clients."""

    def __init__(self, data_dir: Path, port: int = 0) -> None:
        self.data_dir = Path(data_dir)
        self._scenes: dict[int, PreviewScene] = {}
        self._lock = threading.Lock()
        self._stopping = threading.Event()
        self.viser = viser.ViserServer(host="127.0.0.1", port=port, verbose=False)
        self.viser.on_client_connect(self._connect)
        self.viser.on_client_disconnect(self._disconnect)
        self._ticker = threading.Thread(target=self._tick, name="preview-ticker", daemon=True)
        self._ticker.start()

    @property
    def port(self) -> int:
        """The loopback port viser listens on."""
        return self.viser.get_port()

    def scene_count(self) -> int:
        """Number of live scenes (connected clients with a trajectory)."""
        with self._lock:
            return len(self._scenes)

    def frames_for(
        self, trajectory_file: bytes, wearer: dict[str, float] | None
    ) -> MechanismFrames:
        """Drawing data of a trajectory file for the wearer it was solved for."""
        trajectory = from_bytes(trajectory_file)
        exo = build_model(Wearer(**wearer) if wearer else None)
        if exo.identity != trajectory.model_identity:
            raise PreviewError("the trajectory was solved for another robot model")
        with SHARED_MODEL_LOCK:  # a HybridModel is not thread-safe
            return mechanism_frames(shared_hybrid_model(exo), exo, trajectory)

    def _connect(self, client: viser.ClientHandle) -> None:
        path = request_path(self.viser, client.client_id).partition("?")[0]
        loading = client.gui.add_markdown("Closing the mechanism's loops at every instant…")
        try:
            if not path.startswith(SCENE_PATH_PREFIX):
                raise SceneNotFound(path)
            handed = spool.take(self.data_dir, path.removeprefix(SCENE_PATH_PREFIX))
            frames = self.frames_for(handed.trajectory_file, handed.wearer)
        except (PreviewError, HybridModelError, ModelError, ValueError) as error:
            loading.content = f"**This preview cannot be shown.** {error}"
            return
        loading.remove()
        scene = PreviewScene(client, frames, handed.title)
        with self._lock:
            self._scenes[client.client_id] = scene

    def _disconnect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            self._scenes.pop(client.client_id, None)

    def _tick(self) -> None:
        last = time.monotonic()
        while not self._stopping.wait(TICK_S):
            now = time.monotonic()
            with self._lock:
                scenes = list(self._scenes.values())
            for scene in scenes:
                scene.advance(now - last)
            last = now

    def stop(self) -> None:
        """Stop the ticker and the viser server (its threads and port)."""
        self._stopping.set()
        self._ticker.join()
        self.viser.stop()
