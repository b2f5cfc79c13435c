"""Who reaches the console: the passcode, its rate limit, and the one filter on viser's incoming messages.

With a passcode (every console served beyond localhost has one) a browser sees only a passcode prompt;
its scene and panels are built once it is admitted (console/ui/app.py). Until then everything its
connection sends is dropped at the one place where viser dispatches incoming messages, except what the
prompt itself needs: the first camera message (viser registers a client with it) and plain value updates
of the prompt's own two widgets, its text field and its Enter button. A connection that keeps sending
anything else is closed, an address may have only a few connections waiting at the prompt, and a new
connection from a locked-out address is closed at once (the close reason says for how long).

Whatever the passcode, share-URL requests are never answered (viser registers them for anyone; they would
open a public tunnel to the console), and viser-form messages are dropped from everyone: viser keeps any
form-dirty uuid in the broadcast buffer it replays to every later connection, and the console builds no
forms.

Wrong passcodes are counted per remote address (not per browser tab: a reload is a new client id); after
``max_attempts`` failures the address is locked out, the lockout doubling with every further failure. One
address's failures never refuse another address: an attacker flooding guesses cannot lock the operator
out. Each failure is logged (logger ``console.access``: address and time) but never written to the
console's event log; the System panel shows one summary line instead (``AccessGuard.summary``).

The filter replaces private viser methods (viser 1.1.1): ``check_viser_dispatch`` verifies that viser
still dispatches the way this module expects before anything is installed, and tests/security/ fails if
it does not.
"""

from __future__ import annotations

import asyncio
import contextlib
import hashlib
import hmac
import inspect
import ipaddress
import logging
import math
import secrets
import threading
import time
from collections import Counter
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

import viser
from viser import _messages as M

from console.errors import UserError

log = logging.getLogger("console.access")

MIN_PASSCODE_CHARS = 12
MAX_PASSCODE_CHARS = 256  # also the longest text the prompt's field accepts from an unadmitted browser
ALWAYS_DROPPED = (M.ShareUrlRequest, M.ShareUrlDisconnect, M.GuiFormDirtyMessage, M.GuiFormSubmitMessage)


# ---- the passcode ------------------------------------------------------------------------------------


def resolve_passcode(given: str | None, local: bool) -> tuple[str | None, bool]:
    """The passcode to serve with and whether it was generated here.

    A given passcode must have at least ``MIN_PASSCODE_CHARS`` characters (UserError otherwise). Without
    one, a local console needs none and a console served beyond localhost gets a random one, which the
    caller prints with the URL."""
    if given:
        if len(given) < MIN_PASSCODE_CHARS:
            raise UserError(f"the passcode must have at least {MIN_PASSCODE_CHARS} characters (it has "
                            f"{len(given)}): choose a longer one, or leave --passcode out on a non-local "
                            "--host to get a random one printed at start")
        if len(given) > MAX_PASSCODE_CHARS:
            raise UserError(f"the passcode must have at most {MAX_PASSCODE_CHARS} characters")
        return given, False
    if local:
        return None, False
    return secrets.token_urlsafe(12), True  # 16 characters, 96 random bits


def passcode_matches(given: str, expected: str) -> bool:
    """Constant-time, and the time does not depend on the lengths either."""
    return hmac.compare_digest(hashlib.sha256(given.encode()).digest(), hashlib.sha256(expected.encode()).digest())


def address_key(host: str) -> str:
    """What failures are counted against: the IPv4 address, or the /64 network of an IPv6 one (one
    machine usually has a whole /64)."""
    try:
        ip = ipaddress.ip_address(host.split("%")[0])
    except ValueError:
        return host
    if isinstance(ip, ipaddress.IPv6Address):
        if ip.ipv4_mapped is not None:
            return str(ip.ipv4_mapped)
        return str(ipaddress.IPv6Network((ip, 64), strict=False))
    return str(ip)


@dataclass
class _Failures:
    count: int = 0
    last: float = 0.0
    locked_until: float = 0.0


class PasscodeGate:
    """Compares passcodes and rate-limits wrong ones per remote address (exponential lockout)."""

    def __init__(self, passcode: str, max_attempts: int = 3, lockout_s: float = 5.0, max_lockout_s: float = 900.0,
                 forget_after_s: float = 3600.0, max_addresses: int = 10_000,
                 clock: Callable[[], float] = time.monotonic, wall_clock: Callable[[], float] = time.time):
        self._passcode = passcode
        self.max_attempts, self.lockout_s, self.max_lockout_s = max_attempts, lockout_s, max_lockout_s
        self.forget_after_s, self.max_addresses = forget_after_s, max_addresses
        self.clock, self.wall_clock = clock, wall_clock
        self._lock = threading.Lock()
        self._failures: dict[str, _Failures] = {}
        self.wrong = 0  # wrong passcodes compared
        self.refused_locked = 0  # attempts refused without comparing (address locked out)
        self.last_wrong: tuple[str, float] | None = None  # (address, wall time)
        self._wrong_keys: set[str] = set()  # addresses that ever failed (bounded like _failures)

    def check(self, address: str, given: str) -> tuple[bool, str | None]:
        """(admitted, why not). A locked-out address is refused without even comparing."""
        key = address_key(address)
        lock_s = 0.0
        with self._lock:
            now = self.clock()
            rec = self._failures.get(key)
            if rec is not None and now >= rec.locked_until and now - rec.last > self.forget_after_s:
                del self._failures[key]
                rec = None
            if rec is not None and now < rec.locked_until:
                self.refused_locked += 1
                return False, f"too many wrong passcodes: try again in {math.ceil(rec.locked_until - now)} s"
            if passcode_matches(given, self._passcode):
                self._failures.pop(key, None)
                return True, None
            if rec is None:
                rec = self._failures[key] = _Failures()
            rec.count += 1
            rec.last = now
            if rec.count >= self.max_attempts:
                lock_s = min(self.lockout_s * 2 ** (rec.count - self.max_attempts), self.max_lockout_s)
                rec.locked_until = now + lock_s
            self.wrong += 1
            wall = self.wall_clock()
            self.last_wrong = (address, wall)
            if len(self._wrong_keys) < self.max_addresses:
                self._wrong_keys.add(key)
            count = rec.count
            self._prune(now)
        log.warning("wrong passcode from %s at %s (%d in a row from this address%s)", address,
                    time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(wall)), count,
                    f"; locked for {lock_s:.0f} s" if lock_s else "")
        return False, "wrong passcode" + (f"; locked for {lock_s:.0f} s" if lock_s else "")

    def locked_for(self, address: str) -> float:
        """Seconds this address stays locked out (0 when it may try)."""
        with self._lock:
            rec = self._failures.get(address_key(address))
            return max(0.0, rec.locked_until - self.clock()) if rec is not None else 0.0

    def failures(self, address: str) -> int:
        with self._lock:
            rec = self._failures.get(address_key(address))
            return rec.count if rec is not None else 0

    @property
    def addresses_failed(self) -> int:
        return len(self._wrong_keys)

    def _prune(self, now: float) -> None:
        """Keep the table bounded (many addresses): drop the longest-quiet unlocked entries first."""
        if len(self._failures) <= self.max_addresses:
            return
        by_age = sorted(self._failures.items(), key=lambda kv: (now < kv[1].locked_until, kv[1].last))
        for key, _ in by_age[: len(self._failures) - int(self.max_addresses * 0.9)]:
            del self._failures[key]


class ActionLimiter:
    """One run at a time and at most one start per ``period_s``: for costly actions (the report build)."""

    def __init__(self, period_s: float, clock: Callable[[], float] = time.monotonic):
        self.period_s, self.clock = period_s, clock
        self._lock = threading.Lock()
        self._busy = False
        self._last = -math.inf

    @contextlib.contextmanager
    def slot(self) -> Iterator[float]:
        """Yields 0.0 when the action may run now, else the seconds to wait (then it must not run)."""
        with self._lock:
            now = self.clock()
            wait = 1.0 if self._busy else max(0.0, self._last + self.period_s - now)
            if wait <= 0:
                self._busy, self._last = True, now
        if wait > 0:
            yield wait
            return
        try:
            yield 0.0
        finally:
            with self._lock:
                self._busy = False


# ---- the filter on viser's dispatch ------------------------------------------------------------------


def check_viser_dispatch() -> None:
    """Fail loudly unless viser dispatches incoming messages the way AccessGuard relies on.

    In viser 1.1.1 every message a connection sends is deserialised by ``_message_consumer`` and handed to
    ``handle_incoming``, which calls ``self._handle_incoming_message`` (the server's handlers) and
    ``client_connection._handle_incoming_message`` (that connection's handlers), both looked up on the
    instance at each message; the server's connect callbacks run before the consumer starts; the raw
    websocket is in ``_live_connections``. AccessGuard replaces those two methods per instance."""
    from viser.infra import _infra

    ws_cls = _infra.WebsockServer
    try:
        worker = inspect.getsource(ws_cls._background_worker)
        module = inspect.getsource(_infra)
    except (OSError, TypeError, AttributeError) as err:
        raise UserError(f"cannot read viser's message dispatch to guard it ({err}): install viser==1.1.1") from None
    problems = [f"WebsockServer.{name} is gone" for name in ("_incoming_handlers", "_client_connect_cb",
                                                              "_client_disconnect_cb", "_live_connections")
                if f"self.{name}" not in module]
    if not inspect.iscoroutinefunction(getattr(ws_cls, "_handle_incoming_message", None)):
        problems.append("WebsockServer._handle_incoming_message is gone")
    expected = ["self._handle_incoming_message(client_id, message)",
                "client_connection._handle_incoming_message(client_id, message)",
                "self._live_connections[client_id] = connection",
                "for cb in self._client_connect_cb:",
                "_message_consumer(connection, handle_incoming, message_class)"]
    problems += [f"viser no longer dispatches with `{e}`" for e in expected if e not in worker]
    if not problems and worker.index(expected[3]) > worker.index(expected[4]):
        problems.append("viser reads messages before its connect callbacks run")
    if worker.count("_handle_incoming_message") != 2:
        problems.append("viser dispatches incoming messages from more than the two known places")
    if "handle_message(message)" not in inspect.getsource(_infra._message_consumer):
        problems.append("viser's message consumer changed")
    for cls in ALWAYS_DROPPED + (M.ViewerCameraMessage, M.GuiUpdateMessage):
        if getattr(M, cls.__name__, None) is not cls:
            problems.append(f"viser message {cls.__name__} changed")
    if problems:
        raise UserError(f"viser {viser.__version__} changed how it dispatches messages, so the access guard "
                        f"cannot be installed ({'; '.join(problems)}): install viser==1.1.1")


def _remote_host(connection) -> str:
    try:
        peer = connection.remote_address
        return str(peer[0]) if peer else "unknown"
    except Exception:
        return "unknown"


@dataclass
class _Connection:
    host: str
    key: str
    websocket: object | None
    allowed: frozenset[str] = frozenset()  # the prompt's widget uuids
    cameras: int = 0
    dropped: int = 0
    closing: bool = False


@dataclass
class AccessGuard:
    """Admission for one ViserServer: the passcode prompt and the filter on every incoming message.

    Without a passcode (a local console) everyone is admitted, as before; the share-URL and form
    messages are dropped all the same."""

    server: viser.ViserServer
    passcode: str | None = None
    max_pending_per_address: int = 16  # connections of one address waiting at the prompt
    max_dropped: int = 64  # messages an unadmitted connection may send that are not the prompt's
    gate: PasscodeGate | None = None
    counts: Counter = field(default_factory=Counter)
    dropped_types: Counter = field(default_factory=Counter)  # what unadmitted connections sent, by type

    def __post_init__(self) -> None:
        if self.gate is None and self.passcode:
            self.gate = PasscodeGate(self.passcode)
        self._lock = threading.Lock()
        self._connections: dict[int, _Connection] = {}
        self._admitted: set[int] = set()
        self._installed = False

    @property
    def gated(self) -> bool:
        return self.gate is not None

    # ---- installing ----------------------------------------------------------------------------------

    def install(self) -> None:
        """Hook viser's dispatch. Call right after the ViserServer started, before any UI callback."""
        if self._installed:
            return
        check_viser_dispatch()
        ws = self.server._websock_server
        for cls in (M.ShareUrlRequest, M.ShareUrlDisconnect):  # never answered, whoever asks
            ws._incoming_handlers.pop(cls, None)
        ws._handle_incoming_message = self._filtered(ws._handle_incoming_message, client_scope=False)
        ws.on_client_connect(self._on_connection)
        ws.on_client_disconnect(self._on_connection_closed)
        self._installed = True
        # A connection accepted before the hook would bypass it: close it; browsers reconnect through it.
        ws.disconnect_all_clients()

    def _filtered(self, dispatch, client_scope: bool):
        async def filtered(client_id: int, message: M.Message) -> None:
            if self._allows(client_id, message, client_scope):
                await dispatch(client_id, message)

        filtered.__wrapped__ = dispatch  # type: ignore[attr-defined]
        return filtered

    async def _on_connection(self, conn) -> None:
        """Runs on viser's event loop for every new websocket, before its first message is read."""
        websocket = self.server._websock_server._live_connections.get(conn.client_id)
        host = _remote_host(websocket)
        conn._handle_incoming_message = self._filtered(conn._handle_incoming_message, client_scope=True)
        key = address_key(host)
        with self._lock:
            waiting = sum(1 for cid, c in self._connections.items() if c.key == key and cid not in self._admitted)
            self._connections[conn.client_id] = _Connection(host, key, websocket)
            self.counts["connections"] += 1
        if not self.gated or websocket is None:
            return
        if waiting >= self.max_pending_per_address:
            why, counter = "too many connections from this address are waiting for the passcode", "refused_crowded"
        elif (locked := self.gate.locked_for(host)) > 0:  # nothing is built for it: a flood costs little
            why, counter = f"too many wrong passcodes: try again in {math.ceil(locked)} s", "refused_locked_out"
        else:
            return
        with self._lock:
            self.counts[counter] += 1
            self._connections[conn.client_id].closing = True
        await websocket.close(1008, why)

    async def _on_connection_closed(self, conn) -> None:
        with self._lock:
            gone = self._connections.pop(conn.client_id, None)
            if gone is not None and conn.client_id not in self._admitted and self.gated:
                self.counts["left_unadmitted"] += 1

    # ---- the decision --------------------------------------------------------------------------------

    def _allows(self, client_id: int, message: M.Message, client_scope: bool) -> bool:
        """Each message passes here twice (server handlers, then the connection's): the counting and the
        one-time camera allowance happen only in the connection's pass."""
        if isinstance(message, ALWAYS_DROPPED):
            if client_scope:
                with self._lock:
                    self.counts[f"dropped_{type(message).__name__}"] += 1
            return False
        if not self.gated:
            return True
        with self._lock:
            if client_id in self._admitted:
                return client_id in self._connections
            conn = self._connections.get(client_id)
            if conn is None or conn.closing:
                return False
            if isinstance(message, M.ViewerCameraMessage):
                if client_scope and conn.cameras == 0:  # registers the client: it gets the prompt
                    conn.cameras = 1
                    return True
                return False
            if (isinstance(message, M.GuiUpdateMessage) and message.uuid in conn.allowed
                    and _plain_value_update(message.updates)):
                return True
            if not client_scope:
                return False
            conn.dropped += 1
            self.counts["dropped"] += 1
            self.dropped_types[type(message).__name__] += 1
            if conn.dropped <= self.max_dropped or conn.websocket is None:
                return False
            conn.closing = True
            websocket = conn.websocket
            self.counts["closed_noisy"] += 1
        asyncio.get_running_loop().create_task(websocket.close(1008, "messages before the passcode"))
        return False

    # ---- admission -----------------------------------------------------------------------------------

    def is_admitted(self, client_id: int | None) -> bool:
        if not self.gated:
            return True
        with self._lock:
            return client_id in self._admitted

    def address(self, client_id: int) -> str | None:
        with self._lock:
            conn = self._connections.get(client_id)
            return conn.host if conn is not None else None

    def failures(self, client_id: int) -> int:
        """Wrong passcodes counted against this client's address (0 without a gate)."""
        address = self.address(client_id)
        return self.gate.failures(address) if self.gate is not None and address is not None else 0

    def forget(self, client_id: int) -> bool:
        """A client left (viser's disconnect callback): whether it had been admitted."""
        if not self.gated:
            return True
        with self._lock:
            if client_id in self._admitted:
                self._admitted.discard(client_id)
                return True
            return False

    def _admit(self, client_id: int) -> bool:
        with self._lock:
            conn = self._connections.get(client_id)
            if conn is None or conn.closing:
                return False
            conn.allowed = frozenset()
            self._admitted.add(client_id)
            self.counts["admitted"] += 1
            return True

    def ask(self, client: viser.ClientHandle, on_admit: Callable[[viser.ClientHandle], None]) -> None:
        """Show only a passcode prompt to this client; build its console once admitted."""
        assert self.gate is not None, "ask() needs a passcode"
        g = client.gui
        modal = g.add_modal("Dressing console: passcode")
        with modal:
            g.add_markdown("This console controls a robot next to a person. Enter the passcode.")
            field_ = g.add_text("Passcode", "")
            enter = g.add_button("Enter")
            message = g.add_markdown("")
        with self._lock:
            conn = self._connections.get(client.client_id)
            if conn is not None:
                conn.allowed = frozenset({field_._impl.uuid, enter._impl.uuid})
        busy = threading.Lock()

        @enter.on_click
        def _(event: viser.GuiEvent) -> None:
            if event.client_id != client.client_id or not busy.acquire(blocking=False):
                return
            try:
                address = self.address(client.client_id)
                if address is None or self.is_admitted(client.client_id):
                    return
                ok, why = self.gate.check(address, str(field_.value))
                if not ok:
                    message.content = f"**{why}**"
                    field_.value = ""
                    return
                if not self._admit(client.client_id):
                    return
                log.info("client %d admitted from %s", client.client_id, address)
                modal.close()
                on_admit(client)
            finally:
                busy.release()

    # ---- what the System panel shows -----------------------------------------------------------------

    def summary(self) -> str:
        """One line: connections never admitted, wrong passcodes, dropped messages (empty when none)."""
        with self._lock:
            waiting = sum(1 for cid in self._connections if cid not in self._admitted)
            counts = Counter(self.counts)
        parts = []
        never = counts["connections"] - counts["admitted"] - waiting
        if self.gated and (never > 0 or waiting):
            parts.append(f"{max(never, 0)} connections never admitted, {waiting} at the prompt")
        gate = self.gate
        if gate is not None and gate.wrong:
            address, wall = gate.last_wrong or ("?", 0.0)
            parts.append(f"{gate.wrong} wrong passcodes from {gate.addresses_failed} addresses (last {address} "
                         f"at {time.strftime('%H:%M:%S', time.localtime(wall))}), {gate.refused_locked} refused "
                         "while locked out")
        dropped = counts["dropped"] + sum(v for k, v in counts.items() if k.startswith("dropped_"))
        if dropped:
            parts.append(f"{dropped} messages dropped")
        closed = counts["closed_noisy"] + counts["refused_crowded"] + counts["refused_locked_out"]
        if closed:
            parts.append(f"{closed} connections closed")
        return "access: " + " · ".join(parts) if parts else ""


def _plain_value_update(updates: object) -> bool:
    """What the prompt's widgets send: ``{"value": text}`` (the field) or ``{"value": True}`` (Enter)."""
    if not isinstance(updates, dict) or set(updates) != {"value"}:
        return False
    value = updates["value"]
    return value is True or (isinstance(value, str) and len(value) <= MAX_PASSCODE_CHARS)
