/* The timing diagram of a supervised run (the seed's Figures 6.5 and 6.6), drawn as SVG.
   MbdTimeline.draw(container, data, options) draws the rows, marks and spans that
   mbd.supervision.timeline.timeline_data computes; MbdTimeline.fromEvents(events, origin, end, faults, software)
   computes the same data in the browser from the supervisor's events (the live view).
   Plain DOM, no library, no network. */
(function (global) {
  "use strict";
  var SVG = "http://www.w3.org/2000/svg";
  var COLOURS = {ok: "#3a9a4a", bad: "#d0342c", unknown: "#c8c8c8", hwTrue: "#3b6fb6", hwFalse: "#e8eef7",
                 repair: "#f2c94c"};
  var MARKS = {fault: "#000000", detection: "#d08a00", diagnosis: "#7a3fb0", "no-diagnosis": "#a00000",
               finding: "#b07a3f", escalation: "#c00060", recovered: "#2a7a3a"};

  function el(name, attrs, text) {
    var node = document.createElementNS(SVG, name);
    for (var key in attrs) { node.setAttribute(key, attrs[key]); }
    if (text !== undefined) { node.textContent = text; }
    return node;
  }

  function colour(row, value) {
    if (value === null || value === undefined) { return COLOURS.unknown; }
    if (row.hardware) { return value ? COLOURS.hwTrue : COLOURS.hwFalse; }
    return value ? COLOURS.ok : COLOURS.bad;
  }

  function sets(diagnoses) {
    return diagnoses.map(function (d) { return "{" + d.join(",") + "}"; }).join(" ");
  }

  /* The port of timeline_data: events are {kind, at, ...} objects as the event log writes them. */
  function fromEvents(events, origin, end, faults, software) {
    var byAtom = {}, marks = [], spans = [], open = {}, planned = null;
    (faults || []).forEach(function (f) { marks.push({at: f[0] - origin, kind: "fault", label: f[1]}); });
    events.slice().sort(function (a, b) { return a.at - b.at; }).forEach(function (e) {
      var at = Math.max(e.at - origin, 0);
      switch (e.kind) {
        case "observation": (byAtom[e.atom] = byAtom[e.atom] || []).push([at, e.value]); break;
        case "detection":
          marks.push({at: at, kind: "detection", label: Object.keys(e.observations || {}).filter(function (k) {
            return e.observations[k] === false; }).sort().join(", ")}); break;
        case "diagnosis": marks.push({at: at, kind: "diagnosis", label: "AB: " + sets(e.diagnoses)}); break;
        case "no-diagnosis": marks.push({at: at, kind: "no-diagnosis", label: "no diagnosis"}); break;
        case "plan": planned = [at, "restart " + (e.stop_order.length ? e.stop_order : e.chosen).join(" ")]; break;
        case "repair-started": open[e.attempt] = [at, "restart " + e.stop_order.join(" ")]; planned = null; break;
        case "repair":
          var begun = open[e.attempt] || (e.started_at > 0 ? [Math.max(e.started_at - origin, 0),
                      "restart " + e.stopped.join(" ")] : null) || planned || [at, "restart " + e.stopped.join(" ")];
          delete open[e.attempt]; planned = null;
          spans.push({start: begun[0], end: Math.max(at, begun[0]), label: begun[1], outcome: e.outcome}); break;
        case "finding": marks.push({at: at, kind: "finding", label: "finding: " + sets(e.diagnoses)}); break;
        case "escalation": marks.push({at: at, kind: "escalation", label: "escalated: " + e.component}); break;
        case "recovered": marks.push({at: at, kind: "recovered", label: "recovered"}); break;
      }
    });
    var width = Math.max(end - origin, 0);
    Object.keys(open).forEach(function (k) { spans.push({start: open[k][0], end: width, label: open[k][1], outcome: ""}); });
    if (planned) { spans.push({start: planned[0], end: width, label: planned[1], outcome: ""}); }
    var atoms = Object.keys(byAtom);
    var known = software || [];
    events.forEach(function (e) { if (!software && e.kind === "started" && e.software) { known = e.software; } });
    software = atoms.filter(function (a) { return known.indexOf(a) >= 0; }).sort();
    var hardware = atoms.filter(function (a) { return known.indexOf(a) < 0; }).sort();
    var rows = software.concat(hardware).map(function (atom) {
      var changes = byAtom[atom].sort(function (a, b) { return a[0] - b[0]; }), segments = [];
      for (var i = 0; i < changes.length; i++) {
        var next = i + 1 < changes.length ? changes[i + 1][0] : width;
        if (next > changes[i][0]) { segments.push({start: changes[i][0], width: next - changes[i][0], value: changes[i][1]}); }
      }
      return {atom: atom, hardware: hardware.indexOf(atom) >= 0, segments: segments};
    });
    marks.sort(function (a, b) { return a.at - b.at; });
    return {origin: origin, end: width, rows: rows, marks: marks, spans: spans};
  }

  /* options.from: the left edge in seconds since data.origin (the live view's window). */
  function draw(container, data, options) {
    options = options || {};
    var from = options.from || 0, to = Math.max(data.end, from + 1);
    var label = 190, right = 12, top = 32, rowH = 14, bottom = 46;
    var width = Math.max(container.clientWidth || 900, 480), plot = width - label - right;
    var height = top + rowH * data.rows.length + bottom;
    var x = function (t) { return label + plot * (Math.min(Math.max(t, from), to) - from) / (to - from); };
    var svg = el("svg", {xmlns: SVG, width: width, height: height, viewBox: "0 0 " + width + " " + height,
                         "class": "timeline-svg", role: "img"});
    svg.appendChild(el("title", {}, data.title || "timing diagram"));
    data.spans.forEach(function (s) {
      if (s.end < from) { return; }
      var r = el("rect", {x: x(s.start), y: top - 4, width: Math.max(x(s.end) - x(s.start), 1),
                          height: rowH * data.rows.length + 8, fill: COLOURS.repair, "fill-opacity": 0.35,
                          "class": "span"});
      r.appendChild(el("title", {}, s.label + (s.outcome ? " (" + s.outcome + ")" : " (running)")));
      svg.appendChild(r);
    });
    data.rows.forEach(function (row, i) {
      var y = top + i * rowH;
      svg.appendChild(el("text", {x: label - 6, y: y + rowH - 4, "text-anchor": "end", "class": "row-label"}, row.atom));
      row.segments.forEach(function (s) {
        if (s.start + s.width < from || s.start > to) { return; }
        var r = el("rect", {x: x(s.start), y: y + 2, width: Math.max(x(s.start + s.width) - x(s.start), 0.5),
                            height: rowH - 4, fill: colour(row, s.value)});
        r.appendChild(el("title", {}, row.atom + " = " + (s.value === null ? "unknown" : s.value) +
                                      " from " + s.start.toFixed(2) + " s"));
        svg.appendChild(r);
      });
    });
    var base = top + rowH * data.rows.length;
    svg.appendChild(el("line", {x1: label, x2: label + plot, y1: base + 4, y2: base + 4, stroke: "#444"}));
    var step = Math.pow(10, Math.floor(Math.log10((to - from) / 4 || 1)));
    if ((to - from) / step > 10) { step *= 5; } else if ((to - from) / step > 5) { step *= 2; }
    for (var t = Math.ceil(from / step) * step; t <= to + 1e-9; t += step) {
      svg.appendChild(el("line", {x1: x(t), x2: x(t), y1: base + 4, y2: base + 8, stroke: "#444"}));
      svg.appendChild(el("text", {x: x(t), y: base + 19, "text-anchor": "middle", "class": "tick"},
                         String(Math.round(t * 100) / 100)));
    }
    svg.appendChild(el("text", {x: label + plot / 2, y: base + 36, "text-anchor": "middle", "class": "tick"},
                       options.axis || "seconds since the run started"));
    var lane = 0;
    data.marks.forEach(function (m) {
      if (m.at < from || m.at > to) { return; }
      var stroke = MARKS[m.kind] || "#555";
      var dash = m.kind === "fault" ? "5,3" : m.kind === "detection" ? "2,2" : "";
      var line = el("line", {x1: x(m.at), x2: x(m.at), y1: top - 6, y2: base + 4, stroke: stroke,
                             "stroke-width": m.kind === "diagnosis" ? 1.6 : 1, "stroke-dasharray": dash,
                             "class": "mark mark-" + m.kind});
      line.appendChild(el("title", {}, m.kind + " at " + m.at.toFixed(2) + " s: " + m.label));
      svg.appendChild(line);
      if (m.kind !== "detection" && m.kind !== "recovered") {
        var near = x(m.at) > label + plot * 0.7;
        svg.appendChild(el("text", {x: x(m.at) + (near ? -2 : 2), y: 11 + (lane++ % 2) * 12, fill: stroke,
                                    "text-anchor": near ? "end" : "start", "class": "mark-label"}, m.label));
      }
    });
    container.textContent = "";
    container.appendChild(svg);
    return svg;
  }

  global.MbdTimeline = {draw: draw, fromEvents: fromEvents};
})(typeof window !== "undefined" ? window : this);
