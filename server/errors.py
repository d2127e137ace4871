"""Exceptions of the service; each carries what the API needs to answer with it."""

from __future__ import annotations


class ServiceError(Exception):
    """Base of every error raised on purpose by ``server``."""

    status_code = 500
    code = "service_error"

    def __init__(self, message: str, *, field: str | None = None) -> None:
        super().__init__(message)
        self.message = message
        self.field = field


class InvalidInput(ServiceError):
    """A request is well-formed but refers to something it must not (field and reason)."""

    status_code = 422
    code = "invalid_input"


class NotAuthenticated(ServiceError):
    """No valid, unexpired session came with the request."""

    status_code = 401
    code = "not_authenticated"


class Forbidden(ServiceError):
    """The caller's role does not allow this operation."""

    status_code = 403
    code = "forbidden"


class NotFound(ServiceError):
    """The object does not exist or is not visible to the caller."""

    status_code = 404
    code = "not_found"

    def __init__(self, kind: str, object_id: int | str) -> None:
        super().__init__(f"{kind} {object_id} not found")
        self.kind = kind
        self.object_id = object_id


class Conflict(ServiceError):
    """The object's state does not allow the operation (e.g. cancelling a finished job)."""

    status_code = 409
    code = "conflict"


class TooManyAttempts(ServiceError):
    """Logins exceeded an allowance (failures of a name, a client's rate, concurrent
    password checks); retry after ``retry_after_s`` [s]."""

    status_code = 429
    code = "too_many_attempts"

    def __init__(self, retry_after_s: float, reason: str = "too many failed logins") -> None:
        super().__init__(f"{reason}; retry in {max(retry_after_s, 1):.0f} s")
        self.retry_after_s = retry_after_s


class TooManyJobs(ServiceError):
    """A user has ``limit`` jobs queued or running already."""

    status_code = 429
    code = "too_many_jobs"

    def __init__(self, active: int, limit: int) -> None:
        super().__init__(
            f"you have {active} jobs queued or running (limit {limit}); "
            "wait for one to finish or cancel one",
            field="patient_id",
        )
        self.active = active
        self.limit = limit


class LeaseLost(ServiceError):
    """A worker's lease on a job was taken over; its result must not be stored."""

    code = "lease_lost"

    def __init__(self, job_id: int, worker_id: str) -> None:
        super().__init__(f"worker {worker_id} no longer holds the lease of job {job_id}")
        self.job_id = job_id
        self.worker_id = worker_id


class RunnerNotFound(ServiceError):
    """``Settings.job_runner`` does not name an importable callable."""

    code = "runner_not_found"


class PayloadTooLarge(ServiceError):
    """A request body exceeds ``Settings.payload_limit_bytes``."""

    status_code = 413
    code = "request_entity_too_large"

    def __init__(self, size_bytes: int, limit_bytes: int) -> None:
        super().__init__(f"body of {size_bytes} bytes or more exceeds the limit of {limit_bytes}")
        self.size_bytes = size_bytes
        self.limit_bytes = limit_bytes


class DatabaseBusy(ServiceError):
    """Another transaction held a lock longer than a request may wait for it (SQLite's busy
    timeout, PostgreSQL's lock_timeout of a read): the transaction that met it changed
    nothing; retry."""

    status_code = 503
    code = "database_busy"


class DatabaseUnavailable(ServiceError):
    """The database is out of reach (the connection lost or refused, the server shutting
    down, the file unusable): retry later."""

    status_code = 503
    code = "database_unavailable"


class SupervisorUnavailable(ServiceError):
    """The hardware supervisor process does not answer (not running, or busy too long)."""

    status_code = 503
    code = "supervisor_unavailable"


class SupervisorRefused(ServiceError):
    """The supervisor refused the command now; ``code`` is its one-word reason."""

    status_code = 409

    def __init__(self, code: str, message: str) -> None:
        super().__init__(message)
        self.code = code
