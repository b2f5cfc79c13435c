// Gamepad bridge, browser side. console/ui/gamepad_bridge.py runs this file in the console page
// (viser's RunJavascriptMessage: the text becomes the body of a function) with one line appended:
//
//     install({uuid: "<hidden text input>", period_ms: 50, heartbeat_ms: 1000});
//
// Every period it reads navigator.getGamepads() and sends one JSON report to the server by writing
// the hidden GUI text input through viser's own GuiUpdateMessage, so the server sees an ordinary
// GUI update carrying this browser's client id. Reports while a pad is idle are thinned to one per
// heartbeat; the first idle report after activity is always sent, so a release is never missed.
// The Gamepad API exists only in a secure context (https, or http on localhost / 127.0.0.1): the
// report says so and the console shows it in the Teleop panel.

function install(cfg) {
  "use strict";
  const previous = window.__consoleGamepad;
  if (previous && typeof previous.stop === "function") previous.stop();  // re-injected after a reconnect

  let seq = 0;
  let lastActive = false;
  let lastStatus = "";
  let lastSent = -Infinity;

  function send(report) {
    const viewer = window.__viserMutable;
    if (!viewer || typeof viewer.sendMessage !== "function") return false;
    viewer.sendMessage({ type: "GuiUpdateMessage", uuid: cfg.uuid, updates: { value: JSON.stringify(report) } });
    return true;
  }

  function connectedPads() {
    if (typeof navigator.getGamepads !== "function") return [];
    try {
      return Array.from(navigator.getGamepads() || []).filter((p) => p && p.connected);
    } catch (err) {
      return [];  // a permissions policy can forbid the API even where it exists
    }
  }

  function finite(x) {
    const v = Number(x);
    return Number.isFinite(v) ? Math.round(v * 1000) / 1000 : 0;
  }

  function poll() {
    const secure = window.isSecureContext === true;
    const api = typeof navigator.getGamepads === "function";
    const pads = secure && api ? connectedPads() : [];
    const pad = pads.find((p) => p.mapping === "standard") || pads[0] || null;
    const visible = document.visibilityState !== "hidden";
    const report = {
      v: 1, seq: seq + 1, secure: secure, api: api, visible: visible, count: pads.length,
      id: pad ? String(pad.id).slice(0, 120) : null, mapping: pad ? String(pad.mapping) : null,
      axes: [], buttons: [], values: [],
    };
    if (pad && visible) {  // a hidden page reports no input, so the robot stops
      report.axes = Array.from(pad.axes).slice(0, 8).map(finite);
      const buttons = Array.from(pad.buttons).slice(0, 20);
      report.buttons = buttons.map((b) => Boolean(b && b.pressed));
      report.values = buttons.map((b) => finite(b ? b.value : 0));
    }
    const active = report.axes.some((a) => Math.abs(a) > 0.05) || report.buttons.some((b) => b)
      || report.values.some((x) => x > 0.05);
    const status = JSON.stringify([secure, api, visible, report.id, report.mapping, pads.length]);
    const now = performance.now();
    if (active || lastActive || status !== lastStatus || now - lastSent >= cfg.heartbeat_ms) {
      if (send(report)) {
        seq += 1;
        lastActive = active;
        lastStatus = status;
        lastSent = now;
      }
    }
  }

  const timer = setInterval(poll, cfg.period_ms);
  document.addEventListener("visibilitychange", poll);
  window.__consoleGamepad = {
    cfg: cfg,
    poll: poll,
    stop: function () {
      clearInterval(timer);
      document.removeEventListener("visibilitychange", poll);
    },
  };
  poll();
}
