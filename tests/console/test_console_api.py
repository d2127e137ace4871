"""The console's routes over HTTP and websocket: roles, objects, origins, one source of truth;
/health reporting the preview process.

Motion types come from the solver's own definitions; the actuator series and the 3D preview
(page and websocket) answer exactly as ``GET /trajectories/{id}`` does for each role, with
HTML sentences instead of JSON where a person sees the answer.
"""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path

import httpx
import pytest
import viser
import websockets
from console_service import password_of
from console_world import World
from websockets.sync.client import connect

from solver.ocp.params import _RANGES, PARAMS_OF, SERVICE_SET, parameter_specs

ROLES = ("anonymous", "admin", "engineer", "ther_b", "ther_a")


def cookie_client(world: World, username: str) -> httpx.Client:
    """A client holding the console's cookie session of ``username`` (anonymous: none)."""
    client = httpx.Client(base_url=world.service.url, timeout=30)
    if username != "anonymous":
        client.post(
            "/api/v1/auth/login", json={"username": username, "password": password_of(username)}
        ).raise_for_status()
    return client


@pytest.fixture(scope="module")
def clients(world: World) -> dict[str, httpx.Client]:
    return {role: cookie_client(world, role) for role in ROLES}


def test_parameter_specs_cover_every_field_with_its_range() -> None:
    for kind, cls in PARAMS_OF.items():
        specs = {spec.name: spec for spec in parameter_specs(kind)}
        # every field a person sets; the service's own (start_joints_rad) has no form field
        assert list(specs) == [item.name for item in fields(cls) if item.name not in SERVICE_SET]
        assert not SERVICE_SET & set(specs)
        for name, spec in specs.items():
            assert spec.help, f"{kind}.{name} has no help text"
            if name in _RANGES:
                assert (spec.lower, spec.upper, spec.unit) == _RANGES[name]
    walk = {spec.name: spec for spec in parameter_specs("walk")}
    assert walk["steps"].kind == "integer"
    assert walk["first_foot"].kind == "choice" and walk["first_foot"].choices == ("right", "left")
    stand = {spec.name: spec for spec in parameter_specs("stand")}
    assert stand["com_rise_m"].optional
    assert stand["start"].choices == ("standing", "sitting", "measured")


def test_motion_types_are_the_solvers_definitions(clients: dict[str, httpx.Client]) -> None:
    got = {role: c.get("/api/v1/motion-types").status_code for role, c in clients.items()}
    assert got == {"anonymous": 401, "admin": 200, "engineer": 200, "ther_b": 200, "ther_a": 200}
    types = clients["ther_a"].get("/api/v1/motion-types").json()
    assert [t["name"] for t in types] == list(PARAMS_OF)
    for motion in types:
        expected = [spec.name for spec in parameter_specs(motion["name"])]
        assert [p["name"] for p in motion["parameters"]] == expected
        assert [b["name"] for b in motion["backends"]] == ["fddp", "casadi"]
    sit = {p["name"]: p for p in types[0]["parameters"]}
    assert sit["duration_s"] | {"help": ""} == {
        "name": "duration_s",
        "kind": "number",
        "default": 1.5,
        "lower": 0.5,
        "upper": 10.0,
        "unit": "s",
        "help": "",
        "choices": [],
        "optional": False,
    }


def test_actuator_series_roles(world: World, clients: dict[str, httpx.Client]) -> None:
    path = f"/api/v1/trajectories/{world.trajectory_id}/actuator-series"
    got = {role: c.get(path).status_code for role, c in clients.items()}
    assert got == {"anonymous": 401, "admin": 403, "engineer": 200, "ther_b": 404, "ther_a": 200}
    data = clients["ther_a"].get(path).json()
    assert len(data["series"]) == 21 and len(data["series"]["t"]) > 10
    assert data["limits"]["right_knee_actuator"] == [-0.064, 0.09]
    assert data["units"]["spine_actuator_1"] == "m"


def test_preview_page_roles_answer_in_sentences(
    world: World, clients: dict[str, httpx.Client]
) -> None:
    path = f"/console/preview/{world.trajectory_id}"
    answers = {role: c.get(path) for role, c in clients.items()}
    assert {role: a.status_code for role, a in answers.items()} == {
        "anonymous": 401,
        "admin": 403,  # the role may not preview, as on GET /trajectories/{id}
        "engineer": 200,
        "ther_b": 404,
        "ther_a": 200,
    }
    assert "viser" in answers["ther_a"].text.lower()
    for role in ("anonymous", "admin", "ther_b"):
        answer = answers[role]
        assert answer.headers["content-type"].startswith("text/html")
        assert "{" not in answer.text.split("<body", 1)[1] and "Traceback" not in answer.text
    assert "not yours" in answers["ther_b"].text
    assert "not logged in" in answers["anonymous"].text
    assert "role does not allow" in answers["admin"].text


def test_health_reports_the_preview_process_once_started(
    world: World, clients: dict[str, httpx.Client]
) -> None:
    assert clients["ther_a"].get(f"/console/preview/{world.trajectory_id}").status_code == 200
    health = httpx.get(f"{world.service.url}/api/v1/health").json()
    assert health["preview"] == {"alive": True, "restarts": 0, "last_exit_code": None}, health
    pid = world.service.preview_pid()
    assert Path(f"/proc/{pid}").exists()


def _open(world: World, client: httpx.Client, origin: str | None) -> int | None:
    """Open the preview websocket as ``client``; None when accepted, else the close code.

    websockets' synchronous client: Playwright's sync API leaves an event loop running in
    this thread after a browser test, where ``asyncio.run`` would refuse to start."""
    url = world.service.url.replace("http://", "ws://") + f"/console/preview/{world.trajectory_id}"
    headers = {"Cookie": "; ".join(f"{k}={v}" for k, v in client.cookies.items())}
    try:
        with connect(
            url,
            additional_headers=headers,
            origin=origin,
            subprotocols=[f"viser-v{viser.__version__}"],
            open_timeout=90,
        ) as socket:
            socket.recv(timeout=20)  # the scene's first messages
            return None
    except websockets.InvalidStatus as refused:
        return refused.response.status_code


def test_preview_websocket_refuses_others_and_other_origins(
    world: World, clients: dict[str, httpx.Client]
) -> None:
    origin = world.service.url
    got = {
        "ther_a": _open(world, clients["ther_a"], origin),
        "ther_b": _open(world, clients["ther_b"], origin),
        "anonymous": _open(world, clients["anonymous"], origin),
        "cross-origin": _open(world, clients["ther_a"], "http://evil.example"),
    }
    assert got["ther_a"] is None
    assert got["ther_b"] == got["anonymous"] == got["cross-origin"] == 403
