"""The approval rule, in one place for the API and the hardware supervisor.

A trajectory is approved only while an approval's ``content_hash`` equals the SHA-256 of the
stored file as it is now (recomputed, never read from a column): a file changed after its
review has no approval. Approving needs a passed solver validation and is audited.
"""

from __future__ import annotations

import hashlib

from sqlalchemy import select
from sqlalchemy.orm import Session

from server.audit import chain
from server.errors import Conflict
from server.models import Approval, Trajectory


def file_sha256(trajectory: Trajectory) -> str:
    """SHA-256 (hex) of the stored file, recomputed: the stored hash column is not trusted."""
    return hashlib.sha256(trajectory.file).hexdigest()


def current_approval(
    session: Session, trajectory: Trajectory, digest: str | None = None
) -> Approval | None:
    """The newest approval whose hash is the file's current hash (``digest``), if any."""
    return session.scalars(
        select(Approval)
        .where(
            Approval.trajectory_id == trajectory.id,
            Approval.content_hash == (digest or file_sha256(trajectory)),
        )
        .order_by(Approval.id.desc())
        .limit(1)
    ).first()


def require_approval(session: Session, trajectory: Trajectory, field: str) -> Approval:
    """The trajectory's current approval; Conflict (naming ``field``) if it has none now."""
    approval = current_approval(session, trajectory)
    if approval is None:
        raise Conflict(
            f"trajectory {trajectory.id} is not approved at its current content", field=field
        )
    return approval


def approve(
    session: Session, trajectory: Trajectory, user: chain.Actor, content_hash: str
) -> Approval:
    """Record ``user``'s approval of ``trajectory`` as reviewed at ``content_hash``, audited.

    Conflict if the validation failed, the hash is not the file's current one, or the
    trajectory is already approved at it.
    """
    if not trajectory.validation_passed:
        raise Conflict("trajectory failed validation and cannot be approved")
    digest = file_sha256(trajectory)
    if content_hash != digest:
        raise Conflict("content_hash is not the trajectory's current hash", field="content_hash")
    if current_approval(session, trajectory, digest) is not None:
        raise Conflict(f"trajectory {trajectory.id} is already approved")
    approval = Approval(trajectory_id=trajectory.id, approved_by_id=user.id, content_hash=digest)
    session.add(approval)
    session.flush()
    chain.append(
        session,
        "trajectory.approve",
        actor=user,
        target=f"trajectory:{trajectory.id}",
        details={"content_hash": digest, "approval_id": approval.id},
    )
    return approval
