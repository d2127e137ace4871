"""Errors of the preview package."""

from __future__ import annotations


class PreviewError(Exception):
    """Base of every preview error."""


class PreviewUnavailable(PreviewError):
    """The preview process is not running (no address file, or it does not answer)."""

    def __init__(self, reason: str) -> None:
        super().__init__(f"the 3D preview is not available: {reason}")
        self.reason = reason


class SceneNotFound(PreviewError):
    """A scene token that was never handed over, already used, or expired."""

    def __init__(self, token: str) -> None:
        super().__init__(f"no preview scene {token[:8]}...: it expired or was already opened")
        self.token = token
