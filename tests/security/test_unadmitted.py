"""A client without the passcode, speaking raw viser messages, reaches nothing (issue 15).

The console is real (``console_factory``: sim robot, control loop at 20 Hz, web server on port 0) and has
one admitted operator on 127.0.0.1. The attacker, on 127.0.0.2, sends every message kind a browser can
send and more: GUI updates with the operator's real widget ids, its own prompt's ids with forged props,
and random ids; button holds and hotkeys; clicks on the operator's scene nodes and the scene; gizmo
drags; uploads; share-URL requests; form-dirty junk (20 x 1 MB ids); garbage bytes; and 200 connections.
Nothing actuates, nothing is stored or replayed to a later connection, no notification or event-log line
reaches or comes from it, and memory stays within 50 MB of the start.
"""

from __future__ import annotations

import inspect
import json
import subprocess
import sys
import time
import uuid
from pathlib import Path

import numpy as np
import pytest
from viser import _messages as M

from console.control.snapshot import Mode
from console.errors import UserError
from console.ui.access import check_viser_dispatch
from tests.security.conftest import PASSCODE, enter_counted, new_client, rss_mb, wait_for
from tests.security.wire import RawClient

ATTACKER = "127.0.0.2"
ROOT = Path(__file__).resolve().parents[2]
CHUNK = 50  # messages per connection: below the guard's limit, so each kind is read, not cut off


def _probe_replay(app, source: str = "127.0.0.4") -> tuple[int, set[str]]:
    """What a fresh connection receives before it has entered anything: (bytes, message types)."""
    probe = RawClient(app.port, source)
    probe.announce()
    probe.prompt()
    probe.wait(lambda c: "ReplayDoneMessage" in c.types(), what="end of replay")
    time.sleep(0.3)  # the per-client prompt and anything else still on its way
    result = probe.bytes_received, probe.types()
    probe.close()
    return result


def _attack_messages(app, operator_id: int, attacker_id: int, prompt: tuple[str, str]) -> dict[str, list]:
    """Every kind of message, aimed at the operator's real ids and at random ones."""
    handle = app.server.get_clients()[operator_id]
    widgets = list(handle.gui._gui_input_handle_from_uuid)
    commands = list(handle.gui._command_handle_from_uuid)
    nodes = list(handle.scene._handle_from_node_name)
    # the teleop gizmos exist while the controller shows them; their names are fixed (console/ui/teleop.py)
    gizmos = list(handle.scene._handle_from_transform_controls_name) or ["/teleop/left_target", "/teleop/right_target"]
    assert widgets and commands and nodes, "the operator's console has widgets, hotkeys and scene nodes"
    owners = ("", str(operator_id), str(attacker_id))
    ray = dict(ray_origin=(1.6, -1.6, 1.45), ray_direction=(-0.6, 0.6, -0.5))
    field, enter = prompt
    random_ids = [str(uuid.uuid4()) for _ in range(20)]
    kinds = {
        "gui updates, the operator's ids": [M.GuiUpdateMessage(u, {"value": True}) for u in widgets]
        + [M.GuiUpdateMessage(u, {"value": 1.0}) for u in widgets],
        "gui updates, random ids": [M.GuiUpdateMessage(u, {"value": True}) for u in random_ids],
        "the prompt's ids, forged": [M.GuiUpdateMessage(field, {"label": "hacked"}),
                                     M.GuiUpdateMessage(field, {"value": "x" * 100_000}),
                                     M.GuiUpdateMessage(enter, {"value": True, "disabled": True}),
                                     M.GuiUpdateMessage(enter, {"visible": False}),
                                     M.GuiButtonHoldMessage(enter, 10.0)],
        "button holds": [M.GuiButtonHoldMessage(u, f) for u in widgets for f in (10.0, 20.0)],
        "hotkeys": [M.CommandTriggerMessage(u) for u in commands + random_ids],
        "scene node clicks": [M.SceneNodeClickMessage(n, None, screen_pos=(0.5, 0.5), modifier=m, owner=o, **ray)
                              for n in nodes for o in owners for m in (None, "shift")],
        "scene clicks": [M.ScenePointerMessage("click", screen_pos=((0.5, 0.5),), modifier=None, **ray),
                         M.ScenePointerMessage("rect-select", ray_origin=None, ray_direction=None,
                                               screen_pos=((0.1, 0.1), (0.9, 0.9)), modifier=None)],
        "node drags": [M.SceneNodeDragMessage(p, n, None, (0.0, 0.0, 0.0), (0.5, 0.5), (0.1, 0.0, 0.0), (0.6, 0.5),
                                              "left", None, o) for n in nodes[:5] for o in owners
                       for p in ("start", "update", "end")],
        "gizmo drags": [m for g in gizmos for o in owners for m in (
            M.TransformControlsDragStartMessage(g, o),
            M.TransformControlsUpdateMessage(g, (1.0, 0.0, 0.0, 0.0), (0.9, 0.3, 1.2), o),
            M.TransformControlsDragEndMessage(g, o))],
        "uploads": [M.FileTransferStartUpload(u, "t1", "x.bin", "application/octet-stream", 1, 5)
                    for u in widgets[:10] + [field]] + [M.FileTransferPart(field, "t1", 0, b"12345")],
        "renders": [M.GetRenderResponseMessage(b"\0" * 1000, str(uuid.uuid4()))],
        "share urls": [M.ShareUrlRequest(), M.ShareUrlDisconnect(), M.ShareUrlRequest()],
        "form junk": [M.GuiFormSubmitMessage(str(uuid.uuid4())), M.GuiFormDirtyMessage(field)],
        "cameras": [M.ViewerCameraMessage((1.0, 0.0, 0.0, 0.0), (float(i), 0.0, 1.0), 1.0, 0.01, 100.0, 10, 10,
                                          (0.0, 0.0, 0.0), (0.0, 0.0, 1.0)) for i in range(10)],
    }
    return kinds


def attack_process(app, what: str, *args: int) -> dict:
    """Run attack traffic from another process (tests/security/wire.py), so RSS here is the server's."""
    proc = subprocess.run([sys.executable, "-m", "tests.security.wire", what, str(app.port), ATTACKER,
                           *map(str, args)], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _left(app) -> int:
    return app.ui.access.counts["left_unadmitted"]


def _send_and_close(app, source: str, messages: list, announce: bool = True) -> RawClient:
    """One connection: (announce,) send, close, and wait until the server is done with it."""
    left = _left(app)
    client = RawClient(app.port, source)
    if announce:
        client.announce()
        client.prompt()
    for m in messages:
        client.send(m)
    client.close()
    wait_for(lambda: _left(app) > left, message=lambda: f"connection from {source} never closed on the server")
    return client


def test_the_guard_relies_on_viser_dispatch_as_it_is(gated):
    """Fails loudly when viser changes the private dispatch the guard replaces (console/ui/access.py)."""
    check_viser_dispatch()  # raises UserError naming what changed
    app, operator = gated
    ws = app.server._websock_server
    assert hasattr(ws._handle_incoming_message, "__wrapped__"), "the server's dispatch goes through the guard"
    assert M.ShareUrlRequest not in ws._incoming_handlers and M.ShareUrlDisconnect not in ws._incoming_handlers

    # Behaviour, not only source: a handler on the server and on the attacker's own connection sees the
    # operator's messages and never the attacker's.
    seen: list[tuple[int, str]] = []
    ws.register_handler(M.GuiUpdateMessage, lambda cid, msg: seen.append((cid, msg.uuid)))
    before = set(app.server.get_clients())
    attacker = RawClient(app.port, ATTACKER)
    attacker.announce()
    field, enter = attacker.prompt()
    cid = new_client(app, before)
    conn_seen: list[str] = []
    app.server.get_clients()[cid]._websock_connection.register_handler(
        M.GuiUpdateMessage, lambda _cid, msg: conn_seen.append(msg.uuid))
    junk = str(uuid.uuid4())
    attacker.send(M.GuiUpdateMessage(junk, {"value": True}))
    attacker.send(M.GuiUpdateMessage(field, {"value": "a-wrong-passcode"}))  # the prompt's own: passes
    handle = app.server.get_clients()[operator.client_id]
    stop = next(u for u, h in handle.gui._gui_input_handle_from_uuid.items() if getattr(h, "label", "") == "STOP")
    operator.send(M.GuiUpdateMessage(stop, {"value": True}))
    wait_for(lambda: (operator.client_id, stop) in seen and field in conn_seen, message=lambda: (seen, conn_seen))
    assert junk not in conn_seen and all(u != junk for _, u in seen)
    assert app.ui.access.counts["dropped"] >= 1
    attacker.close()


def test_a_changed_viser_dispatch_stops_the_console(monkeypatch):
    """If viser dispatched messages some other way, the guard would not see them: refuse to serve."""
    real = inspect.getsource

    def changed(obj):
        return real(obj).replace("client_connection._handle_incoming_message(client_id, message)",
                                 "client_connection.dispatch(client_id, message)")

    monkeypatch.setattr(inspect, "getsource", changed)
    with pytest.raises(UserError, match="changed how it dispatches messages"):
        check_viser_dispatch()


def test_an_unadmitted_client_reaches_nothing(gated, monkeypatch):
    app, operator = gated
    ws = app.server._websock_server
    access, ctx = app.ui.access, app.ui.ctx
    wait_for(lambda: app.loop.bus.latest() is not None and app.loop.bus.latest().q_target is not None)

    # ---- what we compare against -----------------------------------------------------------------------
    replay_bytes, replay_types = _probe_replay(app)
    buffered = len(ws._broadcast_buffer.message_from_id)
    rss_start = rss_mb()
    log_start = list(ctx.log)
    snap0 = app.loop.bus.latest()
    posted: list = []
    real_post = app.loop.post
    monkeypatch.setattr(app.loop, "post", lambda intent: (posted.append(intent), real_post(intent))[1])
    share_calls: list = []
    monkeypatch.setattr(app.server, "request_share_url", lambda *a, **k: share_calls.append(a))
    monkeypatch.setattr(app.server, "disconnect_share_url", lambda *a, **k: share_calls.append(a))

    # ---- one attacker connection stays open through everything, to see what reaches it ------------------
    before = set(app.server.get_clients())
    watcher = RawClient(app.port, ATTACKER)
    watcher.announce()
    prompt = watcher.prompt()
    attacker_id = new_client(app, before)
    kinds = _attack_messages(app, operator.client_id, attacker_id, prompt)

    # ---- before announcing itself (viser never registers it) -------------------------------------------
    _send_and_close(app, ATTACKER, kinds["share urls"] + kinds["gui updates, random ids"] + kinds["form junk"],
                    announce=False)
    print(f"\nRSS +{rss_mb() - rss_start:.1f} MB after the first connection")

    # ---- every kind, CHUNK messages per connection ---------------------------------------------------
    sent = 0
    for messages in kinds.values():
        for i in range(0, len(messages), CHUNK):
            _send_and_close(app, ATTACKER, messages[i:i + CHUNK])
            sent += len(messages[i:i + CHUNK])
    # form-dirty junk as in the issue: 20 x 1 MB ids (from another process: this one is the server's)
    left = _left(app)
    assert attack_process(app, "junk", 20, 1_000_000)["notifications"] == 0
    wait_for(lambda: _left(app) > left)
    sent += 20
    print(f"RSS +{rss_mb() - rss_start:.1f} MB after every kind and 20 MB of form junk")
    # one that keeps going is cut off; so is one that sends garbage
    noisy = RawClient(app.port, ATTACKER)
    noisy.announce()
    noisy.prompt()
    for _ in range(200):
        if not noisy.send(M.GuiUpdateMessage(str(uuid.uuid4()), {"value": True})):
            break
    noisy.wait(lambda c: c.closed.is_set(), what="the server closing a noisy connection")
    garbage = RawClient(app.port, ATTACKER)
    garbage.send_raw(b"\xc1 not msgpack")
    garbage.wait(lambda c: c.closed.is_set(), what="the server closing on garbage")

    # ---- the operator's events reach the operator, never the attacker -------------------------------
    ctx.notify_all("Control handed over", "a test event for admitted consoles")
    ctx.notify(app.server.get_clients()[attacker_id], "Not allowed", "to an unadmitted client")
    operator.wait(lambda c: c.of_type("NotificationShowMessage"), what="the operator's notification")

    print(f"RSS +{rss_mb() - rss_start:.1f} MB before the 200 connections")
    # ---- 200 connections, 20 at a time, each announcing, sending a little junk, leaving ---------------
    left = _left(app)
    result = attack_process(app, "churn", 200, 20)
    assert result == {"errors": [], "notifications": 0}, result
    wait_for(lambda: _left(app) >= left + 200, timeout=60, message=lambda: (_left(app) - left, access.counts))
    assert access.counts["refused_crowded"] > 0, "20 at once from one address: some are turned away"

    # ---- the barrier: the watcher's own prompt still answers, so everything before it was handled ----
    gate = app.ui.gate.gate
    for i in range(3):  # three wrong ones lock the address out
        enter_counted(watcher, f"not-the-passcode-{i}", prompt, gate)
    enter_counted(watcher, PASSCODE, prompt, gate)  # the right one, from a locked-out address: refused
    assert gate.refused_locked > 0
    time.sleep(0.5)

    # ---- nothing actuated -----------------------------------------------------------------------------
    assert posted == [], posted
    assert share_calls == []
    snap = app.loop.bus.latest()
    assert snap.mode == Mode.HOLD and snap0.mode == Mode.HOLD
    assert np.allclose(snap.q_target, snap0.q_target, atol=1e-9), "the commanded target never moved"
    assert snap.controller_id == operator.client_id
    assert not access.is_admitted(attacker_id) and attacker_id not in app.ui.clients
    assert app.store.trials() == [] and app.store.participants() == []

    # ---- nothing stored, nothing replayed ---------------------------------------------------------------
    assert len(ws._broadcast_buffer.message_from_id) == buffered, "the broadcast buffer did not grow"
    after_bytes, after_types = _probe_replay(app, "127.0.0.5")
    assert after_types == replay_types
    assert abs(after_bytes - replay_bytes) < 4096, (replay_bytes, after_bytes)

    # ---- no notification or log line reached it or came from it ---------------------------------------
    assert not watcher.of_type("NotificationShowMessage", "FileTransferStartDownload")
    assert watcher.labels() <= {"Passcode", "Enter"}, watcher.labels()
    new_lines = [line for line in ctx.log if line not in log_start]
    assert [line.split("  ", 1)[1] for line in new_lines] == [
        "Control handed over: a test event for admitted consoles"], new_lines
    assert "connections never admitted" in access.summary(), "counted instead, in one line"
    system = app.ui.clients[operator.client_id].system
    wait_for(lambda: "connections never admitted" in system.sections.content, message=lambda: system.sections.content)

    # ---- memory ------------------------------------------------------------------------------------------
    watcher.close()
    grown = rss_mb() - rss_start
    print(f"\nunadmitted attack: {sent} messages of {len(kinds)} kinds + 200 connections; RSS grew {grown:.1f} MB; "
          f"{access.summary()}")
    assert grown < 50, f"RSS grew {grown:.0f} MB"

    # ---- and the operator still works -------------------------------------------------------------------
    handle = app.server.get_clients()[operator.client_id]
    stop = next(u for u, h in handle.gui._gui_input_handle_from_uuid.items() if getattr(h, "label", "") == "STOP")
    operator.send(M.GuiUpdateMessage(stop, {"value": True}))
    wait_for(lambda: any(getattr(i, "client_id", None) == operator.client_id for i in posted))
