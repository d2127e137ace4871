"""Blocking routes in one thread-pool hop: :func:`in_one_hop` on a sync route.

FastAPI runs a sync route in its thread pool and then validates the route's response in
the pool again: two hops, and under load each costs more than its work, because every hop
waits for the event loop to come round (through every other ready request) three times:
anyio's ``to_thread.run_sync`` yields to the loop before it hands the call to a thread, and
the result comes back as a loop callback, which then wakes the request's task. A route
decorated with :func:`in_one_hop` is an async route whose whole sync body runs in ONE
``anyio.to_thread.run_sync`` call, together with a login renewal that
:func:`server.api.deps.get_auth_session` deferred to it; FastAPI validates an async route's
response inline, on the loop.

The body still runs in the pool, never on the event loop: it opens write transactions,
which on SQLite queue on the process's writer lock (:class:`server.db.sessions.Database`),
and it may wait on the supervisor's channel or on Argon2; on the loop that waiting would
hold up every request, a stop among them. Its errors propagate unchanged, so FastAPI maps
them exactly as it did for the sync route.
"""

from __future__ import annotations

import asyncio
import contextvars
import functools
import inspect
from collections.abc import Awaitable, Callable
from concurrent.futures import ThreadPoolExecutor
from typing import Any, ParamSpec, TypeVar

import anyio
import anyio.to_thread
from fastapi import Request

P = ParamSpec("P")
T = TypeVar("T")

# Request scope key of a login renewal deferred to the route's hop (a callable).
DEFERRED_RENEWAL = "exo.deferred_renewal"
# Attribute of a deferred renewal that runs after the route rather than before it
# (:func:`after_the_route`).
_AFTER_ROUTE = "exo_after_route"
# The request, as the wrapper's own keyword parameter when the route declares none.
_REQUEST_PARAM = "exo_one_hop_request"
_MARK = "exo_in_one_hop"
# Threads of the direct hops. At most as many run as the default limiter of anyio's thread
# pool has tokens (40): a direct hop borrows one, so the API's threads together never hold
# more database connections than the engine's pool has (server/db/engine.py).
_POOL = ThreadPoolExecutor(max_workers=40, thread_name_prefix="exo-hop")


async def run_in_thread(func: Callable[..., T], *args: Any) -> T:
    """``func(*args)`` in a pool thread, handed to it at once: ``anyio.to_thread.run_sync``
    without its two checkpoints before the hand-over (each a round of the event loop through
    every other ready request, under load the most of a hop's cost).

    Otherwise the same: the call borrows a token of anyio's default thread limiter (when none
    is free it waits for one in ``anyio.to_thread.run_sync`` itself), runs in a copy of the
    caller's context, and the caller is shielded from cancellation until it returns.
    """
    limiter = anyio.to_thread.current_default_thread_limiter()
    borrower = object()
    try:
        limiter.acquire_on_behalf_of_nowait(borrower)
    except anyio.WouldBlock:
        return await anyio.to_thread.run_sync(func, *args)
    try:
        context = contextvars.copy_context()
        future = asyncio.get_running_loop().run_in_executor(_POOL, context.run, func, *args)
        with anyio.CancelScope(shield=True):
            return await future
    finally:
        limiter.release_on_behalf_of(borrower)


def in_one_hop(route: Callable[P, T]) -> Callable[P, Awaitable[T]]:
    """``route`` (a sync route function) as an async route running it in one thread hop.

    FastAPI sees ``route``'s own parameters and return annotation (the response model), so
    dependencies, validation and OpenAPI are the sync route's.
    """
    if inspect.iscoroutinefunction(route):
        raise TypeError(f"{route.__qualname__} is async already: it needs no thread hop")
    signature = inspect.signature(route, eval_str=True)
    parameters = list(signature.parameters.values())
    # FastAPI passes the request to one parameter only: the route's own, if it has one.
    own = [p.name for p in parameters if p.annotation is Request]
    request_name = own[0] if own else _REQUEST_PARAM
    if not own:
        if _REQUEST_PARAM in signature.parameters:
            raise TypeError(f"{route.__qualname__} must not name a parameter {_REQUEST_PARAM}")
        parameters.append(
            inspect.Parameter(_REQUEST_PARAM, inspect.Parameter.KEYWORD_ONLY, annotation=Request)
        )

    @functools.wraps(route)
    async def hop(*args: Any, **kwargs: Any) -> T:
        request: Request = kwargs[request_name] if own else kwargs.pop(_REQUEST_PARAM)
        renewal: Callable[[], None] | None = request.scope.pop(DEFERRED_RENEWAL, None)
        return await run_in_thread(_unit, renewal, route, args, kwargs)

    hop.__signature__ = signature.replace(parameters=parameters)  # type: ignore[attr-defined]
    setattr(hop, _MARK, True)
    return hop


def reads_then_one_hop(route: Callable[P, Awaitable[T]]) -> Callable[P, Awaitable[T]]:
    """Mark ``route`` (an async route) as one that reads on the loop first and then hands
    its blocking rest to ONE hop, :func:`route_hop`: a login renewal due on its request
    is deferred to that hop, as for an :func:`in_one_hop` route (and run in a hop of its
    own when the request's read session closes, :func:`server.api.deps.get_read_session`,
    when the route refuses before it).

    For a write whose checks read: the reads share the login lookup's transaction on the
    loop, where a read costs no hop and no thread waiting for the GIL after every
    statement (the sqlite3 module releases it around each one).
    """
    if not inspect.iscoroutinefunction(route):
        raise TypeError(f"{route.__qualname__} is sync: decorate it with in_one_hop instead")
    setattr(route, _MARK, True)
    return route


async def route_hop(request: Request, func: Callable[..., T], *args: Any) -> T:
    """``func(*args)`` in one pool thread (:func:`run_in_thread`), after the login renewal
    deferred to the route serving ``request`` (a :func:`reads_then_one_hop` route), if any."""
    renewal: Callable[[], None] | None = request.scope.pop(DEFERRED_RENEWAL, None)
    return await run_in_thread(_unit, renewal, func, args, {})


def runs_in_one_hop(request: Request) -> bool:
    """Whether the route that serves ``request`` is an :func:`in_one_hop` or a
    :func:`reads_then_one_hop` route."""
    return getattr(request.scope.get("endpoint"), _MARK, False)


def after_the_route(renewal: Callable[[], None]) -> Callable[[], None]:
    """Mark ``renewal`` (one that never raises) to run after its route in the hop, whatever
    the route's outcome: for a route whose work must not wait behind the renewal's write."""
    marked = functools.partial(renewal)
    setattr(marked, _AFTER_ROUTE, True)
    return marked


def _unit(
    renewal: Callable[[], None] | None,
    route: Callable[..., T],
    args: tuple[Any, ...],
    kwargs: dict[str, Any],
) -> T:
    """In the pool thread: the deferred renewal (if any), then the route; or the route, then
    a renewal marked :func:`after_the_route`."""
    if renewal is None:
        return route(*args, **kwargs)
    if getattr(renewal, _AFTER_ROUTE, False):
        try:
            return route(*args, **kwargs)
        finally:
            renewal()
    renewal()
    return route(*args, **kwargs)
