/* The live view of one supervisor: reads /events (server-sent events), never writes.
   The first message is the whole state, each later one a supervisor event and the
   components whose state it changed.  window.mbdStateLog records every component state
   the page showed, with the browser's clock, for tests and for the curious. */
(function () {
  "use strict";
  var WINDOW = 300;  // seconds of history in the strips and the timing diagram
  var asOf = parseFloat(new URLSearchParams(window.location.search).get("at"));  // ?at=UNIX: a past moment
  var state = {components: {}, observations: {}, events: [], software: [], limits: {events: 500, history: 120}};
  /* software observations are the model's (the snapshot's "software"), never told by their names */
  function isSoftware(atom) { return state.software.indexOf(atom) >= 0; }
  var filter = document.getElementById("filter");
  var showObservations = document.getElementById("show-observations");
  var dirty = {events: true, observations: false};
  window.mbdStateLog = [];
  window.mbdEventsSeen = [];

  function now() { return isFinite(asOf) ? asOf : Date.now() / 1000; }

  function clock(at) {
    var d = new Date(at * 1000);
    function two(n) { return (n < 10 ? "0" : "") + n; }
    return two(d.getHours()) + ":" + two(d.getMinutes()) + ":" + two(d.getSeconds()) + "." +
           String(d.getMilliseconds() + 1000).slice(1);
  }

  function ago(at) {
    var s = Math.max(0, now() - at);
    if (s < 60) { return Math.floor(s) + " s"; }
    if (s < 3600) { return Math.floor(s / 60) + " min " + Math.floor(s % 60) + " s"; }
    return Math.floor(s / 3600) + " h " + Math.floor((s % 3600) / 60) + " min";
  }

  function sets(list) { return (list || []).map(function (d) { return "{" + d.join(", ") + "}"; }).join(" or "); }

  function node(tag, cls, text) {
    var e = document.createElement(tag);
    if (cls) { e.className = cls; }
    if (text !== undefined) { e.textContent = text; }
    return e;
  }

  // -- the component graph ----------------------------------------------------------------
  function loadGraph() {
    return fetch("/graph.svg").then(function (r) { return r.text(); }).then(function (svg) {
      document.getElementById("graph").innerHTML = svg;  // our own server's SVG, names escaped
      var names = Array.prototype.map.call(document.querySelectorAll("#graph .node"),
                                           function (g) { return g.getAttribute("data-component"); });
      names.sort().forEach(function (n) { var o = node("option", "", n); o.value = n; filter.appendChild(o); });
      paintComponents(Object.keys(state.components));
    });
  }

  function paintComponents(names) {
    names.forEach(function (name) {
      var info = state.components[name];
      var g = document.querySelector('#graph .node[data-component="' + CSS.escape(name) + '"]');
      if (!info || !g) { return; }
      if (g.getAttribute("data-state") !== info.state) {
        g.setAttribute("data-state", info.state);
        window.mbdStateLog.push({component: name, state: info.state, at: now(), since: info.since});
      }
      var title = g.querySelector("title");
      if (title) { title.textContent = name + ": " + info.state + " since " + clock(info.since); }
    });
  }

  // -- observations -----------------------------------------------------------------------
  function strip(history, hardware) {
    var ns = "http://www.w3.org/2000/svg", w = 160, h = 10, t1 = now(), t0 = t1 - WINDOW;
    var svg = document.createElementNS(ns, "svg");
    svg.setAttribute("width", w); svg.setAttribute("height", h); svg.setAttribute("class", "strip");
    for (var i = 0; i < history.length; i++) {
      var a = Math.max(history[i][0], t0), b = i + 1 < history.length ? history[i + 1][0] : t1;
      if (b <= t0) { continue; }
      var v = history[i][1], r = document.createElementNS(ns, "rect");
      r.setAttribute("x", (w * (a - t0) / WINDOW).toFixed(1)); r.setAttribute("y", 0);
      r.setAttribute("width", Math.max(w * (b - a) / WINDOW, 0.5).toFixed(1)); r.setAttribute("height", h);
      r.setAttribute("fill", v === null ? "#c8c8c8" : hardware ? (v ? "#3b6fb6" : "#e8eef7") : (v ? "#3a9a4a" : "#d0342c"));
      svg.appendChild(r);
    }
    return svg;
  }

  function renderObservations() {
    var body = document.querySelector("#observations tbody");
    var rows = document.createDocumentFragment();
    Object.keys(state.observations).sort(function (a, b) {
      var ha = !isSoftware(a), hb = !isSoftware(b);
      return ha === hb ? (a < b ? -1 : 1) : (ha ? 1 : -1);
    }).forEach(function (atom) {
      var o = state.observations[atom], hardware = !isSoftware(atom);
      var tr = node("tr", hardware ? "hardware" : "software");
      tr.setAttribute("data-atom", atom);
      tr.appendChild(node("td", "atom", atom));
      var text = o.value === null ? "unknown" : String(o.value);
      tr.appendChild(node("td", "value " + text, text));
      tr.appendChild(node("td", "since", ago(o.since)));
      var cell = node("td", "history"); cell.appendChild(strip(o.history, hardware)); tr.appendChild(cell);
      rows.appendChild(tr);
    });
    body.textContent = "";
    body.appendChild(rows);
  }

  // -- events -----------------------------------------------------------------------------
  function describe(e) {
    switch (e.kind) {
      case "started": return "supervising " + e.model + " (pid " + e.pid + ")";
      case "stopped": return e.reason + (e.repair && e.repair !== "none" ? "; repair " + e.repair : "");
      case "observation": return e.atom + " = " + (e.value === null ? "unknown" : e.value);
      case "detection":
        var shown = Object.keys(e.observations).map(function (k) { return k + "=" + e.observations[k]; });
        return shown.length ? shown.join(", ") : "the observations contradict the model";
      case "diagnosis": return sets(e.diagnoses) + "  (conflicts " + sets(e.conflicts).replace(/ or /g, ", ") + ")";
      case "no-diagnosis": return "no diagnosis (" + e.reason + ")";
      case "plan": return (e.dry_run ? "dry run: " : "") + "stop " + e.stop_order.join(" ") + ", start " + e.start_order.join(" ");
      case "repair-started": return "stopping " + e.stop_order.join(" ") + ", then starting " + e.start_order.join(" ");
      case "repair": return e.outcome + ": stopped " + e.stopped.join(" ") + ", started " + e.started.join(" ") +
                            (e.failed && e.failed.length ? ", failed " + e.failed.join(" ") : "") + (e.detail ? " - " + e.detail : "");
      case "action": return e.action + " " + e.component + (e.outcome ? ": " + e.outcome : "");
      case "finding": return sets(e.diagnoses) + (e.detail ? " - " + e.detail : "");
      case "escalation": return e.component + ": " + e.safe_action + (e.detail ? " - " + e.detail : "");
      case "repair-refused": return "refused " + e.chosen.join(" ") + ": " + e.reason;
      case "acknowledged": return "acknowledged by " + e.by + (e.detail ? " - ended " + e.detail : "");
      case "recovered": return "the observations agree with the model again";
    }
    return "";
  }

  function renderEvents() {
    var list = document.getElementById("events"), wanted = filter.value, withObs = showObservations.checked;
    var items = document.createDocumentFragment(), shown = 0;
    for (var i = state.events.length - 1; i >= 0; i--) {
      var e = state.events[i];
      if (e.kind === "observation" && !withObs) { continue; }
      if (wanted && (e.components_named || []).indexOf(wanted) < 0) { continue; }
      var li = node("li", "kind-" + e.kind);
      li.setAttribute("data-kind", e.kind);
      li.setAttribute("data-seq", e.seq);
      li.appendChild(node("span", "at", clock(e.at)));
      li.appendChild(node("span", "kind", e.kind));
      li.appendChild(node("span", "what", describe(e)));
      if (e.explanation && e.explanation.length) {
        var why = node("ul", "why");
        e.explanation.forEach(function (c) { why.appendChild(node("li", "", c.summary)); });
        li.appendChild(why);
      }
      items.appendChild(li);
      shown++;
    }
    list.textContent = "";
    list.appendChild(items);
    document.getElementById("event-count").textContent = shown + " shown of " + state.events.length +
      " held (at most " + state.limits.events + ")";
  }

  // -- the timing diagram -----------------------------------------------------------------
  function renderTimeline() {
    var t1 = now(), first = t1, events = [];
    Object.keys(state.observations).forEach(function (atom) {
      state.observations[atom].history.forEach(function (h) {
        events.push({kind: "observation", at: h[0], atom: atom, value: h[1]});
        first = Math.min(first, h[0]);
      });
    });
    var t0 = Math.max(t1 - WINDOW, Math.min(first, t1 - 30));  // a young run is shown from its start
    state.events.forEach(function (e) { if (e.kind !== "observation" && e.at >= t0) { events.push(e); } });
    var data = MbdTimeline.fromEvents(events, t0, t1, [], state.software);
    MbdTimeline.draw(document.getElementById("timeline"), data, {axis: "seconds, from " + clock(t0) + " to " + clock(t1)});
  }

  // -- the stream -------------------------------------------------------------------------
  function onSnapshot(message) {
    var snap = JSON.parse(message.data);
    state.components = snap.components;
    state.observations = snap.observations;
    state.events = snap.events;
    state.limits = snap.limits;
    state.software = snap.software || [];
    window.mbdSeq = snap.seq;
    document.getElementById("model").textContent = snap.model;
    showEscalated(snap.escalated || "");
    paintComponents(Object.keys(state.components));
    renderObservations();
    renderTimeline();
    dirty.events = true;
    schedule();
  }

  function showEscalated(reason) {
    var banner = document.getElementById("escalated");
    banner.textContent = reason ? "escalated: " + reason : "";
    banner.hidden = !reason;
  }

  function onUpdate(message) {
    var update = JSON.parse(message.data), e = update.event;
    if (update.escalated !== undefined) { showEscalated(update.escalated); }
    window.mbdSeq = e.seq;
    window.mbdEventsSeen.push({kind: e.kind, at: e.at, seen: now(), seq: e.seq});
    if (window.mbdEventsSeen.length > state.limits.events) { window.mbdEventsSeen.shift(); }
    state.events.push(e);
    if (state.events.length > state.limits.events) { state.events.splice(0, state.events.length - state.limits.events); }
    if (e.kind === "observation") {
      var o = state.observations[e.atom] || {history: [], components: e.components_named};
      o.value = e.value; o.since = e.at; o.history.push([e.at, e.value]);
      if (o.history.length > state.limits.history) { o.history.shift(); }
      state.observations[e.atom] = o;
      dirty.observations = true;
    }
    Object.keys(update.components).forEach(function (n) { state.components[n] = update.components[n]; });
    paintComponents(Object.keys(update.components));
    dirty.events = true;
    schedule();
  }

  function connect() {
    var status = document.getElementById("status");
    var source = new EventSource("/events");
    source.addEventListener("snapshot", onSnapshot);
    source.addEventListener("update", onUpdate);
    source.onopen = function () { status.textContent = "live"; status.className = "status live"; };
    source.onerror = function () { status.textContent = "reconnecting"; status.className = "status reconnecting"; };
  }

  var scheduled = false;
  function schedule() {  // many events in a burst are drawn once
    if (scheduled) { return; }
    scheduled = true;
    setTimeout(function () {
      scheduled = false;
      if (dirty.events) { dirty.events = false; renderEvents(); }
      if (dirty.observations) { dirty.observations = false; renderObservations(); }
    }, 30);
  }
  filter.addEventListener("change", function () { dirty.events = true; schedule(); });
  showObservations.addEventListener("change", function () { dirty.events = true; schedule(); });
  setInterval(function () {
    document.getElementById("clock").textContent = clock(now());
    renderObservations();
    renderTimeline();
  }, 1000);
  function lookBack() {  // the view as it was at asOf, from the supervisor's log; no stream
    var status = document.getElementById("status");
    status.textContent = "as of " + clock(asOf) + " (not live)";
    status.className = "status past";
    return fetch("/api/state?at=" + encodeURIComponent(asOf)).then(function (r) { return r.json(); })
      .then(function (snap) { onSnapshot({data: JSON.stringify(snap)}); });
  }
  loadGraph().then(isFinite(asOf) ? lookBack : connect);
})();
