// The fleet page: one row per robot, updated by server-sent events (mbd/fleet/server.py).
"use strict";
(function () {
  const robots = new Map();
  const body = document.querySelector("#fleet tbody");
  const status = document.getElementById("status");

  function sets(list) {
    return list.map((d) => "{" + d.join(", ") + "}").join(" or ");
  }
  function clock(at) {
    return new Date(at * 1000).toLocaleTimeString();
  }
  function cell(row, cls, text) {
    const td = document.createElement("td");
    td.className = cls;
    td.textContent = text;
    row.appendChild(td);
    return td;
  }
  function render() {
    const names = Array.from(robots.keys()).sort();
    body.replaceChildren();
    for (const name of names) {
      const r = robots.get(name);
      const row = document.createElement("tr");
      row.className = r.health;
      row.dataset.robot = r.robot;
      row.dataset.health = r.health;
      cell(row, "robot", r.robot);
      cell(row, "health", r.health);
      cell(row, "phase", r.phase);
      cell(row, "reason", r.reason);
      cell(row, "diagnosis", sets(r.diagnosis));
      cell(row, "repairs", r.repairs + (r.last_repair ? " (last " + r.last_repair + ")" : ""));
      cell(row, "findings", r.findings.length ? sets(r.findings[r.findings.length - 1]) : "");
      cell(row, "at", clock(r.at));
      const live = cell(row, "live-view", "");
      if (r.live_view && /^https?:\/\//.test(r.live_view)) {
        const a = document.createElement("a");
        a.href = r.live_view;
        a.textContent = "open";
        a.rel = "noreferrer";
        live.appendChild(a);
      }
      body.appendChild(row);
    }
    document.getElementById("count").textContent = String(names.length);
  }
  function connect() {
    const source = new EventSource("/events");
    source.addEventListener("snapshot", (e) => {
      robots.clear();
      for (const r of JSON.parse(e.data).robots) robots.set(r.robot, r);
      status.textContent = "live";
      status.className = "status live";
      render();
    });
    source.addEventListener("robot", (e) => {
      const r = JSON.parse(e.data);
      robots.set(r.robot, r);
      render();
    });
    source.onerror = () => {
      status.textContent = "reconnecting";
      status.className = "status reconnecting";
    };
  }
  setInterval(() => {
    document.getElementById("clock").textContent = new Date().toLocaleTimeString();
  }, 1000);
  connect();
})();
