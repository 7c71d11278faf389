// sct-sim teleop: held keys, held hold buttons and the browser's gamepad, sent to the session
// over a websocket of the page's own (docs/design.md §8; the server's side is
// sct_sim/ui/input_channel.py).
//
// The page's panel holds a pairing code for this browser (an element with data-sct-pair); it is
// the channel's first message, so the session knows which viser client the input belongs to.
// Every later message is the whole state and, on the page's clock, until when the page knows
// its earlier state held: an event's time stamp, or for a repeat the time of the page's
// previous check (a frame's poll or the heartbeat) or INPUT_DELAY_MS ago, whichever is later:
// an input event stamped before that has run by now (one that waited behind a slow frame runs
// before the check after it). It is sent when it changes, and while something is held at every
// check (at most every PROOF_MS): each frame, and every HEARTBEAT_MS when no frame is drawn. The
// session moves a held state only for as long as these times say it was held, and keeps
// unmoved held time for 0.5 s at most.
//
// The hold buttons (the same element's data-sct-holds: {label: [axis, sign]}) are found in
// viser's panel by their label, and their real pointer press and release are sent here: viser's
// own hold messages come late on a busy page (its release up to 0.36 s after the pointer's).
(() => {
  "use strict";
  const HEARTBEAT_MS = 100;  // input_channel.HEARTBEAT_S
  const PROOF_MS = 15;  // input_channel.PROOF_S
  // Longest from an input event's time stamp to its handler running before the page's next
  // check: the browser runs queued input before a frame's callbacks and timers.
  const INPUT_DELAY_MS = 50;
  const RETRY_MS = 1000;
  // KeyboardEvent.code (the key's place, whatever the layout) -> [axis, sign]; the README's
  // I/K (±x), J/L (±y), U/O (±z), as panel.py's AXES.
  const KEYS = {
    KeyI: [0, 1], KeyK: [0, -1], KeyJ: [1, 1], KeyL: [1, -1], KeyU: [2, 1], KeyO: [2, -1],
  };
  const held = new Set();
  let holds = {};  // hold button label -> [axis, sign]
  const buttons = new Map();  // pointerId -> {axis, sign, element, touch} of a held hold button
  let pad = null;  // {axes, buttons} of the first standard-layout gamepad, or null
  let socket = null;
  let open = false;
  let seq = 0;
  let last = "";
  let lastSent = -Infinity;
  let lastT = 0;
  let checked = performance.now();  // the previous check's time

  function keysVector() {
    const v = [0, 0, 0];
    for (const code of held) {
      const [axis, sign] = KEYS[code];
      v[axis] += sign;
    }
    for (const {axis, sign} of buttons.values()) v[axis] += sign;
    return v.map((x) => Math.max(-1, Math.min(1, x)));
  }

  function active() {
    return pad !== null && (pad.axes.some((a) => a !== 0) || pad.buttons.some((b) => b));
  }

  // The state: sent if it changed (holding from `changedAt`), or when forced (an event at
  // `at`), or while something is held to say the state still held at `at`, PROOF_MS after the
  // last message.
  function send(force, at, changedAt = at) {
    if (!open) return;
    const state = JSON.stringify({keys: keysVector(), pad});
    const now = performance.now();
    const busy = held.size > 0 || buttons.size > 0 || active();
    const changed = state !== last;
    if (!force && !changed && !(busy && now - lastSent >= PROOF_MS)) return;
    last = state;
    lastSent = now;
    lastT = Math.max(lastT, changed ? changedAt : at);  // never back in time
    seq += 1;
    socket.send(JSON.stringify({seq, t: lastT, keys: keysVector(), pad}));
  }

  // A check (a frame's poll or the heartbeat): the state still held at the previous check, or
  // INPUT_DELAY_MS ago if that is later (an input event stamped before either has run by now);
  // a pad's state that changed holds from now.
  function check() {
    const previous = checked;
    checked = performance.now();
    send(false, Math.max(previous, checked - INPUT_DELAY_MS), checked);
  }

  function releaseAll(e) {
    held.clear();
    buttons.clear();
    pad = null;
    send(true, e ? e.timeStamp : performance.now());
  }

  function typing(target) {
    return target instanceof HTMLElement &&
      (target.isContentEditable || /^(INPUT|TEXTAREA|SELECT)$/.test(target.tagName));
  }

  // Capture phase on window: before viser's hotkeys (which listen further down), so while the
  // channel is open a movement key moves by its real key-down and key-up only.
  window.addEventListener("keydown", (e) => {
    if (!(e.code in KEYS) || e.ctrlKey || e.metaKey || e.altKey || typing(e.target)) return;
    if (!open) return;  // no channel: viser's hotkeys steer as before
    e.stopImmediatePropagation();
    e.preventDefault();
    if (e.repeat || held.has(e.code)) return;
    held.add(e.code);
    send(true, e.timeStamp);
  }, true);
  window.addEventListener("keyup", (e) => {
    if (!held.has(e.code)) return;
    e.stopImmediatePropagation();
    held.delete(e.code);
    send(true, e.timeStamp);
  }, true);

  // A press on a hold button (left button, finger or pen); any sign that it ended ends it: the
  // pointer's release or cancel, its leaving the button, the loss of viser's pointer capture,
  // the last finger lifted.
  function holdButton(target) {
    const element = target instanceof Element ? target.closest("button") : null;
    if (!element || element.disabled) return null;
    const place = holds[element.textContent.trim()];
    return place ? {axis: place[0], sign: place[1], element} : null;
  }
  window.addEventListener("pointerdown", (e) => {
    if (!open || e.button !== 0) return;  // no channel: viser's hold messages steer as before
    const found = holdButton(e.target);
    if (!found) return;
    buttons.set(e.pointerId, {...found, touch: e.pointerType === "touch"});
    send(true, e.timeStamp);
  }, true);
  function endPointer(e) {
    const pressed = buttons.get(e.pointerId);
    if (!pressed) return;
    // (pointerleave does not bubble but reaches this capture listener for every element
    // left: only the button's own counts; viser captures the pointer on the button or a part)
    if (e.type === "pointerleave" && e.target !== pressed.element) return;
    if (e.type === "lostpointercapture" &&
        !(e.target instanceof Node && pressed.element.contains(e.target))) return;
    buttons.delete(e.pointerId);
    send(true, e.timeStamp);
  }
  for (const type of ["pointerup", "pointercancel", "pointerleave", "lostpointercapture"]) {
    window.addEventListener(type, endPointer, true);
  }
  function endTouches(e) {
    if (e.touches.length > 0) return;
    let ended = false;
    for (const [id, pressed] of buttons) {
      if (pressed.touch) ended = buttons.delete(id) || ended;
    }
    if (ended) send(true, e.timeStamp);
  }
  window.addEventListener("touchend", endTouches, true);
  window.addEventListener("touchcancel", endTouches, true);
  window.addEventListener("blur", releaseAll);
  window.addEventListener("pagehide", releaseAll);
  document.addEventListener("visibilitychange", (e) => {
    if (document.visibilityState !== "visible") releaseAll(e);
  });

  function poll() {
    const focused = document.visibilityState === "visible" && document.hasFocus();
    const pads = focused && navigator.getGamepads ? [...navigator.getGamepads()] : [];
    const found = pads.find((p) => p && p.connected && p.mapping === "standard");
    pad = found ? {
      axes: [...found.axes].map((a) => (Number.isFinite(a) ? a : 0)),
      buttons: [...found.buttons].map((b) => !!b.pressed),
    } : null;
    check();
    requestAnimationFrame(poll);
  }

  function connect() {
    const element = document.querySelector("[data-sct-pair]");
    if (!element) {
      setTimeout(connect, 200);  // the panel is not drawn yet
      return;
    }
    const code = element.getAttribute("data-sct-pair");
    try {
      holds = JSON.parse(element.getAttribute("data-sct-holds") || "{}");
    } catch {
      holds = {};
    }
    const scheme = location.protocol === "https:" ? "wss:" : "ws:";
    socket = new WebSocket(`${scheme}//${location.host}/sct_sim/input`);
    socket.onopen = () => {
      socket.send(JSON.stringify({pair: code}));
      open = true;
      last = "";
      send(true, performance.now());
    };
    socket.onclose = () => {
      open = false;
      held.clear();
      buttons.clear();
      setTimeout(connect, RETRY_MS);  // a new viser connection shows a new code
    };
  }

  connect();
  requestAnimationFrame(poll);
  // rAF stops in a hidden tab (which released everything) and waits behind a slow frame; this
  // says "still held" when no frame does.
  setInterval(check, HEARTBEAT_MS);
})();
