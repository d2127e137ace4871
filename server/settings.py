"""The one validated settings object of the service, read from ``EXO_*`` environment variables.

Every component (API, worker, CLI, tests) receives a ``Settings`` instance; nothing below
this module reads the environment.
"""

from __future__ import annotations

from pathlib import Path

from pydantic import AliasChoices, Field, field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from hardware.pacing import CPU_LATENCY_DEVICE

DEFAULT_JOB_RUNNER = "solver.jobs:run_motion"
DEFAULT_PARAMS_CHECKER = "solver.jobs:check_params"


class Settings(BaseSettings):
    """Service configuration; durations are in seconds, sizes in bytes."""

    model_config = SettingsConfigDict(env_prefix="EXO_", extra="forbid", frozen=True)

    data_dir: Path = Field(Path("data"), description="Folder of the SQLite file and logs.")
    database_url: str | None = Field(
        None,
        validation_alias=AliasChoices("EXO_DATABASE_URL", "DATABASE_URL", "database_url"),
        description="SQLAlchemy URL; default: SQLite file `exo.sqlite` in `data_dir`.",
    )
    session_inactivity_timeout_s: float = Field(900.0, gt=0)
    lease_s: float = Field(30.0, gt=0, description="Job lease; renewed by heartbeats.")
    max_attempts: int = Field(3, ge=1, description="Claims of one job before it is failed.")
    payload_limit_bytes: int = Field(1_048_576, ge=1024)
    job_runner: str = Field(DEFAULT_JOB_RUNNER, description="`module:function` of the solver.")
    params_checker: str = Field(
        DEFAULT_PARAMS_CHECKER,
        description="`module:function(kind, params)` checking motion params at POST /motions.",
    )
    api_warm_up: bool = Field(
        True,
        description="At start the API runs the params checker module's warm_up() in a "
        "background thread (the solver's: its imports and models, about 3.6 s of CPU), so the "
        "first POST /motions of a patient does not build them.",
    )
    worker_poll_s: float = Field(0.5, gt=0, description="Idle wait between queue polls.")
    progress_interval_s: float = Field(0.25, gt=0, description="Min. period of progress writes.")
    sse_poll_s: float = Field(0.2, gt=0, description="Period of the progress stream's reads.")
    sse_max_s: float = Field(600.0, gt=0, description="Longest stream before the client resumes.")
    sqlite_busy_timeout_ms: int = Field(10_000, ge=0)
    postgres_read_lock_timeout_ms: int = Field(
        1_000,
        ge=0,
        description="PostgreSQL: the longest a read transaction's statement waits for a lock "
        "(lock_timeout, set for read transactions only; 0: no limit). A read never waits on "
        "a writer (MVCC), only behind an ACCESS EXCLUSIVE lock (a migration): the reads on "
        "the event loop (every request's login lookup, the polled GETs) then hold the loop "
        "at most this long, and the request answers 503 database_busy. Writes wait as "
        "before.",
    )
    postgres_connect_timeout_s: int = Field(
        5,
        ge=2,
        description="PostgreSQL: the longest a new connection may take [s] (psycopg's floor "
        "is 2); a connect_timeout in the database URL wins.",
    )
    login_max_failures: int = Field(5, ge=1, description="Failed logins per name and window.")
    login_window_s: float = Field(60.0, gt=0)
    login_burst: int = Field(20, ge=1, description="Logins one client address may make at once.")
    login_rate_per_s: float = Field(2.0, gt=0, description="Sustained logins per client address.")
    password_checks_max: int = Field(
        4, ge=1, description="Concurrent Argon2 verifications (64 MiB each) per API process."
    )
    password_check_wait_s: float = Field(
        5.0, gt=0, description="Longest wait for a verification slot before a 429."
    )
    max_active_jobs_per_user: int = Field(
        20, ge=1, description="Queued plus running jobs one user may have (429 beyond)."
    )
    cookie_secure: bool | None = Field(
        None,
        description="Secure attribute of the session cookies; unset: on unless the API is "
        "reached by a loopback address.",
    )
    cpu_latency_device: str | None = Field(
        CPU_LATENCY_DEVICE,
        description="While the API runs it holds a 0 us CPU wake-up latency request on this "
        "device where it may (root; as the real-time loop does): idle cores then poll instead "
        "of halting, so a request never meets a cold core, at the cost of idle power. Empty: "
        "no request.",
    )
    console_dir: Path | None = Field(
        None, description="Static console files served at /console; default: console/static."
    )

    @field_validator("job_runner", "params_checker")
    @classmethod
    def _check_import_path(cls, value: str) -> str:
        module, sep, attribute = value.partition(":")
        if not sep or not module or not attribute:
            raise ValueError(f"must read 'module:function', got {value!r}")
        return value

    @field_validator("cpu_latency_device")
    @classmethod
    def _empty_is_none(cls, value: str | None) -> str | None:
        return value or None

    @property
    def resolved_database_url(self) -> str:
        """The database URL in use: the configured one or the SQLite file in ``data_dir``."""
        if self.database_url:
            return self.database_url
        return f"sqlite:///{(self.data_dir / 'exo.sqlite').resolve()}"

    @property
    def heartbeat_s(self) -> float:
        """Period of lease renewals [s]: a third of the lease, so two may be missed."""
        return self.lease_s / 3.0
