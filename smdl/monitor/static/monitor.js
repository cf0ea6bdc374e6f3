// smdl monitor pages: fleet (/), run (/runs/ID), statistics (/machines/SM_ID).
// Plain script, no library, no build step. Every text a robot sent is written with
// textContent (never innerHTML), bidi controls shown as visible codes, long texts cut.
"use strict";

(function () {
  const MAX_TEXT = 2000; // characters of a message shown; the rest is counted
  const MAX_NAME = 200; // characters of a name shown
  const MAX_ROWS = 300; // steps and messages kept in the page
  const SILENT_S = 30; // a running robot silent longer than this is marked
  const BIDI = /[\u061C\u200E\u200F\u202A-\u202E\u2066-\u2069]/g;

  // -- small helpers ------------------------------------------------------------------------
  function $(id) { return document.getElementById(id); }

  function clean(value, max) {
    let text = typeof value === "string" ? value : (value === undefined ? "" : JSON.stringify(value));
    if (text === undefined || text === null) text = String(value);
    max = max || MAX_TEXT;
    let extra = "";
    if (text.length > max) {
      extra = " … (" + (text.length - max) + " more characters)";
      text = text.slice(0, max);
    }
    return text.replace(BIDI, (ch) => "<U+" + ch.codePointAt(0).toString(16).toUpperCase().padStart(4, "0") + ">") + extra;
  }

  function el(tag, cls, text, max) {
    const node = document.createElement(tag);
    if (cls) node.className = cls;
    if (text !== undefined && text !== null) node.textContent = clean(text, max || MAX_NAME);
    return node;
  }

  function setText(node, text, max) { if (node) node.textContent = clean(text, max || MAX_NAME); }

  function seconds(value) {
    if (typeof value !== "number" || !isFinite(value)) return "";
    if (value < 1) return (value * 1000).toFixed(value < 0.01 ? 1 : 0) + " ms";
    if (value < 120) return value.toFixed(value < 10 ? 2 : 1) + " s";
    if (value < 7200) return Math.floor(value / 60) + " min " + Math.floor(value % 60) + " s";
    return Math.floor(value / 3600) + " h " + Math.floor((value % 3600) / 60) + " min";
  }

  function notice(text) {
    const box = $("notice");
    if (!box) return;
    box.hidden = !text;
    setText(box, text || "", MAX_TEXT);
  }

  async function getJSON(url) {
    const answer = await fetch(url, { credentials: "same-origin" });
    if (!answer.ok) {
      let problem = answer.status + " " + answer.statusText;
      try { const body = await answer.json(); if (body && body.error) problem = body.error; } catch (e) { /* not JSON */ }
      throw new Error(problem);
    }
    return answer.json();
  }

  // The id `smdl render diagram` writes for a node (smdl.generate.diagram.graph.stable_id).
  function idPart(name) {
    let out = "";
    for (const ch of String(name)) out += /^[A-Za-z0-9_]$/.test(ch) ? ch : "-" + ch.codePointAt(0).toString(16) + "-";
    return out;
  }
  function nodeId(path) { return "state-" + path.map(idPart).join("."); }
  function pathText(path) { return path.join("/"); }

  function stream(url, onEvent, onState) {
    // EventSource sends Last-Event-ID itself when it reconnects; the server replays from there.
    const source = new EventSource(url);
    const take = (message) => {
      let data;
      try { data = JSON.parse(message.data); } catch (e) { return; }
      if (data && typeof data === "object") onEvent(data, message);
    };
    source.onmessage = take;
    for (const kind of ["run", "started", "transition", "finished", "event", "update", "change"]) source.addEventListener(kind, take);
    source.onopen = () => onState(true);
    source.onerror = () => onState(false);
    return source;
  }

  function liveBadge(open) {
    const badge = $("live");
    if (!badge) return;
    badge.textContent = open ? "live" : "reconnecting…";
    badge.className = open ? "live on" : "live off";
  }

  // -- the run model: what the events say, fed in seq order ----------------------------------
  function newModel() {
    return {
      started: null, machines: { "": [] }, states: { "": new Set() }, active: [], entered: new Map(),
      taken: new Map(), steps: [], messages: [], finished: null, seqs: new Set(), lastSeq: -1,
      lastStamp: null, reached: null,
    };
  }

  function pathOf(event) {
    if (Array.isArray(event.path) && event.path.length && event.path.every((p) => typeof p === "string")) return event.path.slice();
    return typeof event.state === "string" ? [event.state] : null;
  }

  function key(path) { return JSON.stringify(path); }
  function edgeKey(path, outcome) { return pathText(path) + "\u0000" + outcome; }

  function addActive(model, path, stamp) {
    const k = key(path);
    if (!model.active.some((p) => key(p) === k)) model.active.push(path);
    model.entered.set(k, stamp);
  }

  function leave(model, path) {
    model.active = model.active.filter((p) => !(p.length >= path.length && path.every((name, i) => p[i] === name)));
  }

  // The running paths without their enclosing composites: PICK/GRASP, not also PICK.
  function leaves(active) {
    return active.filter((path) => !active.some((other) => other.length > path.length && path.every((name, i) => other[i] === name)));
  }

  function apply(model, event) {
    if (typeof event.seq !== "number" || model.seqs.has(event.seq)) return false;
    model.seqs.add(event.seq);
    model.lastSeq = Math.max(model.lastSeq, event.seq);
    if (typeof event.stamp === "number") model.lastStamp = event.stamp;
    const kind = event.event;
    if (kind === "started") {
      model.started = event;
      model.machines = {};
      if (event.machines && typeof event.machines === "object" && !Array.isArray(event.machines)) {
        for (const [name, edges] of Object.entries(event.machines)) if (Array.isArray(edges)) model.machines[name] = edges;
      }
      if (!model.machines[""]) model.machines[""] = Array.isArray(event.transitions) ? event.transitions : [];
      model.states = {};
      for (const [name, edges] of Object.entries(model.machines)) {
        model.states[name] = new Set(edges.filter((e) => e && typeof e.source === "string").map((e) => e.source));
      }
      model.active = [];
      if (typeof event.initial === "string") addActive(model, [event.initial], event.stamp);
    } else if (kind === "state_entered") {
      const path = pathOf(event);
      if (path) addActive(model, path, event.stamp);
    } else if (kind === "state_exited") {
      const path = pathOf(event);
      if (path) leave(model, path);
    } else if (kind === "transition") {
      const path = pathOf(event);
      if (!path) return true;
      leave(model, path);
      model.steps.push(event);
      const outcome = typeof event.outcome === "string" ? event.outcome : null;
      if (outcome !== null) {
        const k = edgeKey(path, outcome);
        model.taken.set(k, (model.taken.get(k) || 0) + 1);
      }
      const machine = pathText(path.slice(0, -1));
      const target = event.target;
      if (typeof target === "string") {
        if (model.states[machine] && model.states[machine].has(target)) addActive(model, [...path.slice(0, -1), target], event.stamp);
        else if (!machine) model.reached = target;
      }
    } else if (kind === "feedback" || kind === "warning" || kind === "error") {
      model.messages.push(event);
    } else if (kind === "finished") {
      model.finished = event;
      model.active = [];
    }
    return true;
  }

  function missing(model) {
    // "events 10-11 missing": gaps in seq, kept and shown, never papered over
    const gaps = [];
    let expected = 0;
    const seqs = Array.from(model.seqs).sort((a, b) => a - b);
    for (const seq of seqs) {
      if (seq > expected) gaps.push(seq - 1 > expected ? "events " + expected + "-" + (seq - 1) : "event " + expected);
      expected = Math.max(expected, seq + 1);
    }
    return gaps;
  }

  // -- the diagram: smdl's SVG, zoom, pan, fit, follow, lit states, taken edges ---------------
  function Diagram(box, onOpen) {
    this.box = box;
    this.svg = null;
    this.edges = [];
    this.view = null;
    this.full = null;
    this.onOpen = onOpen;
    this.composites = new Map(); // node id -> path of a composite state
    this.nodes = new Map();
    this.lit = [];
    let drag = null;
    box.addEventListener("wheel", (e) => { if (!this.svg) return; e.preventDefault(); this.zoom(e.deltaY < 0 ? 0.8 : 1.25, e); }, { passive: false });
    box.addEventListener("pointerdown", (e) => { if (this.svg) { drag = { x: e.clientX, y: e.clientY, view: this.view.slice() }; } });
    window.addEventListener("pointerup", () => { drag = null; });
    box.addEventListener("pointermove", (e) => {
      if (!drag || !this.svg) return;
      const scale = this.view[2] / Math.max(1, this.box.clientWidth);
      this.view[0] = drag.view[0] - (e.clientX - drag.x) * scale;
      this.view[1] = drag.view[1] - (e.clientY - drag.y) * scale;
      if (Math.abs(e.clientX - drag.x) + Math.abs(e.clientY - drag.y) > 4) this.moved = true;
      this.apply();
    });
    box.addEventListener("click", (e) => {
      if (this.moved) { this.moved = false; return; }
      let node = e.target;
      while (node && node !== box) {
        if (node.id && this.composites.has(node.id)) { this.onOpen(this.composites.get(node.id)); return; }
        node = node.parentNode;
      }
    });
  }

  Diagram.prototype.load = function (text, paths) {
    const parsed = new DOMParser().parseFromString(text, "image/svg+xml");
    const root = parsed.documentElement;
    if (!root || root.nodeName !== "svg" || parsed.getElementsByTagName("parsererror").length) throw new Error("the diagram is not SVG");
    for (const bad of root.querySelectorAll("script, foreignObject")) bad.remove();
    const svg = document.adoptNode(root); // moved, not copied: a 300-state drawing is some 6000 elements
    svg.removeAttribute("width");
    svg.removeAttribute("height");
    svg.setAttribute("preserveAspectRatio", "xMidYMid meet");
    this.box.replaceChildren(svg);
    this.svg = svg;
    const box = (svg.getAttribute("viewBox") || "0 0 100 100").split(/[\s,]+/).map(Number);
    this.full = box.length === 4 && box.every(isFinite) ? box : [0, 0, 100, 100];
    this.view = this.full.slice();
    this.edges = [];
    this.nodes = new Map(); // id -> node or cluster group, read once: each event looks up its states here
    for (const item of svg.querySelectorAll("[id]")) if (!this.nodes.has(item.id)) this.nodes.set(item.id, item);
    for (const group of svg.querySelectorAll("g.edge")) {
      let keys = [];
      try { keys = JSON.parse(group.getAttribute("data-keys") || "[]"); } catch (e) { keys = []; }
      const label = group.querySelector("text");
      this.edges.push({ group, keys: keys.map((k) => k[0] + "\u0000" + k[1]), label, count: null, shown: -1 });
    }
    this.lit = [];
    this.mark(paths);
    this.apply();
  };

  // The boxes of closed nested machines, which open when clicked.
  Diagram.prototype.mark = function (paths) {
    this.composites = new Map();
    if (!this.svg) return;
    for (const path of paths) {
      const found = this.nodes.get(nodeId(path));
      if (found && found.classList.contains("node")) { this.composites.set(found.id, path); found.classList.add("smdl-composite"); }
    }
  };

  Diagram.prototype.apply = function () { if (this.svg) this.svg.setAttribute("viewBox", this.view.join(" ")); };
  Diagram.prototype.fit = function () { if (this.svg) { this.view = this.full.slice(); this.apply(); } };
  Diagram.prototype.zoom = function (factor, at) {
    if (!this.svg) return;
    const [x, y, w, h] = this.view;
    let fx = 0.5, fy = 0.5;
    if (at && at.clientX !== undefined) {
      const rect = this.box.getBoundingClientRect();
      fx = Math.min(1, Math.max(0, (at.clientX - rect.left) / rect.width));
      fy = Math.min(1, Math.max(0, (at.clientY - rect.top) / rect.height));
    }
    const nw = Math.min(this.full[2] * 4, Math.max(20, w * factor));
    const nh = h * nw / w;
    this.view = [x + (w - nw) * fx, y + (h - nh) * fy, nw, nh];
    this.apply();
  };

  // Light the running states (each drawn prefix of each active path) and mark taken edges.
  Diagram.prototype.show = function (active, taken, follow) {
    if (!this.svg) return;
    for (const node of this.lit) node.classList.remove("smdl-active");
    this.lit = [];
    let first = null;
    for (const path of active) {
      for (let size = 1; size <= path.length; size++) {
        const node = this.nodes.get(nodeId(path.slice(0, size)));
        if (node) { node.classList.add("smdl-active"); this.lit.push(node); if (node.classList.contains("node")) first = first || node; }
      }
    }
    // the labels that get their first count are measured first, all of them, then written: one
    // layout, not one per label (a late join onto a long run has hundreds)
    const changed = [];
    for (const edge of this.edges) {
      let count = 0;
      for (const k of edge.keys) count += taken.get(k) || 0;
      if (count === edge.shown) continue;
      edge.shown = count;
      changed.push(edge);
    }
    const right = new Map();
    for (const edge of changed) {
      if (edge.shown > 0 && edge.label && !edge.count) {
        let x = Number(edge.label.getAttribute("x"));
        try { const b = edge.label.getBBox(); x = b.x + b.width; } catch (e) { /* not laid out */ }
        right.set(edge, x);
      }
    }
    for (const edge of changed) {
      const count = edge.shown;
      edge.group.classList.toggle("smdl-taken", count > 0);
      if (count > 0 && edge.label) {
        if (!edge.count) {
          edge.count = document.createElementNS("http://www.w3.org/2000/svg", "text");
          edge.count.setAttribute("class", "smdl-count");
          edge.count.setAttribute("x", String(right.get(edge) + 3));
          edge.count.setAttribute("y", edge.label.getAttribute("y"));
          edge.group.appendChild(edge.count);
        }
        edge.count.textContent = "×" + count;
      } else if (edge.count) { edge.count.textContent = ""; }
    }
    if (follow && first) this.follow(first);
  };

  // Centre the view on a node when it is near or past the edge of the view.
  Diagram.prototype.follow = function (node) {
    const screen = this.svg.getScreenCTM(), own = node.getScreenCTM();
    if (!screen || !own || !node.getBBox) return;
    const b = node.getBBox();
    const centre = new DOMPoint(b.x + b.width / 2, b.y + b.height / 2).matrixTransform(screen.inverse().multiply(own));
    const [x, y, w, h] = this.view;
    if (centre.x < x + w * 0.1 || centre.x > x + w * 0.9 || centre.y < y + h * 0.1 || centre.y > y + h * 0.9) {
      this.view = [centre.x - w / 2, centre.y - h / 2, w, h];
      this.apply();
    }
  };

  // Never taken transitions dashed (the statistics page).
  Diagram.prototype.coverage = function (taken) {
    for (const edge of this.edges) {
      if (!edge.keys.length) continue;
      let count = 0;
      for (const k of edge.keys) count += taken.get(k) || 0;
      edge.group.classList.add(count ? "smdl-taken" : "smdl-never");
      edge.shown = -1;
    }
    this.show([], taken, false);
  };

  async function drawInto(diagram, url, paths) {
    const problems = $("problems");
    const answer = await fetch(url, { credentials: "same-origin" });
    if (answer.ok) {
      diagram.load(await answer.text(), paths);
      problems.hidden = true;
      return true;
    }
    let body = {};
    try { body = await answer.json(); } catch (e) { body = { error: answer.status + " " + answer.statusText }; }
    diagram.box.replaceChildren();
    diagram.svg = null;
    diagram.nodes = new Map();
    problems.hidden = false;
    setText($("problem-text"), (body.error || "the diagram cannot be drawn") + (body.diagnostics && body.diagnostics.length ? ":" : ""), MAX_TEXT);
    const list = $("diagnostics");
    list.replaceChildren();
    for (const d of body.diagnostics || []) {
      const item = el("li", "diagnostic");
      item.append(el("span", "where", (d.file || "") + ":" + d.line + ":" + d.column), " ",
        el("span", "code " + (d.severity === "error" ? "error" : "warning"), d.code), " ", el("span", "text", d.message, MAX_TEXT));
      list.append(item);
    }
    return false;
  }

  function crumbs(opened, onOpen, rootName) {
    const nav = $("crumbs");
    nav.replaceChildren();
    const parts = [[]];
    for (let i = 1; i <= opened.length; i++) parts.push(opened.slice(0, i));
    parts.forEach((path, i) => {
      if (i) nav.append(el("span", "sep", "›"));
      const button = el("button", i === parts.length - 1 ? "crumb here" : "crumb", i ? path[path.length - 1] : rootName);
      button.type = "button";
      button.addEventListener("click", () => onOpen(path));
      nav.append(button);
    });
  }

  function tools(diagram) {
    $("zoom-in").addEventListener("click", () => diagram.zoom(0.8));
    $("zoom-out").addEventListener("click", () => diagram.zoom(1.25));
    $("fit").addEventListener("click", () => diagram.fit());
  }

  // -- the run page -------------------------------------------------------------------------
  async function runPage() {
    const runId = decodeURIComponent(location.pathname.replace(/^\/runs\//, ""));
    const body = document.body;
    body.dataset.state = "";
    let model = newModel();
    const events = []; // every event received, in seq order
    let replaying = false; // the player shows the run up to `position`
    let position = -1;
    let opened = [];
    let rendered = { steps: 0, messages: 0 };
    let pending = false;
    const diagram = new Diagram($("diagram"), (path) => open(path));
    tools(diagram);
    setText($("run-title"), runId);

    let row = null;
    const drawn = open([]); // the diagram, the run row and the events are asked for at once
    stream("/api/runs/" + encodeURIComponent(runId) + "/stream", take, liveBadge);
    try { row = await getJSON("/api/runs/" + encodeURIComponent(runId)); } catch (e) { notice("Run " + clean(runId) + ": " + e.message); }
    if (row) {
      setText($("robot"), row.robot);
      setText($("machine"), row.sm_id);
      $("stats-link").href = "/machines/" + encodeURIComponent(row.sm_id);
      document.title = "smdl monitor: " + clean(row.robot) + " " + clean(row.sm_id);
    }

    function rootName() { return row ? row.sm_id : "machine"; }

    function composites() {
      return Object.keys(model.machines).filter((k) => k).map((k) => k.split("/"));
    }

    async function open(path) {
      opened = path;
      crumbs(opened, open, rootName());
      const url = "/api/runs/" + encodeURIComponent(runId) + "/diagram.svg" + (path.length ? "?open=" + encodeURIComponent(pathText(path)) : "");
      try { await drawInto(diagram, url, composites()); } catch (e) { notice("The diagram could not be shown: " + e.message); }
      diagram.mark(composites()); // the started event may have come while the diagram was on its way
      rendered = { steps: rendered.steps, messages: rendered.messages };
      draw(true);
    }

    function schedule() {
      if (pending) return;
      pending = true;
      requestAnimationFrame(() => { pending = false; draw(false); });
    }

    function draw(full) {
      const shown = model;
      const running = leaves(shown.active);
      body.dataset.state = running.map(pathText).join(",");
      if (shown.finished) body.dataset.result = String(shown.finished.result);
      else delete body.dataset.result;
      setText($("active"), running.map(pathText).join(", ") || (shown.finished ? "(ended)" : shown.reached || "–"));
      setText($("result"), shown.finished ? shown.finished.result : "running");
      $("result").className = "result " + (shown.finished ? String(shown.finished.result).toLowerCase() : "running");
      setText($("outcome"), shown.finished ? (shown.finished.outcome === null ? "none" : shown.finished.outcome) : "–");
      tick();
      diagram.show(shown.active, shown.taken, $("follow").checked);
      const gaps = missing(shown);
      notice(gaps.length ? gaps.join(", ") + " missing" : "");
      const steps = $("steps");
      if (full || shown.steps.length < rendered.steps) { steps.replaceChildren(); rendered.steps = Math.max(0, shown.steps.length - MAX_ROWS); }
      for (let i = rendered.steps; i < shown.steps.length; i++) {
        const step = shown.steps[i];
        const tr = el("tr");
        const outcome = typeof step.outcome === "string" ? step.outcome : "(none)";
        tr.append(el("td", "num", String(step.seq)), el("td", "name", pathText(pathOf(step) || [])),
          el("td", "outcome", outcome), el("td", "num", seconds(step.duration_s)), el("td", "name", step.target === null ? "–" : step.target));
        steps.insertBefore(tr, steps.firstChild);
      }
      rendered.steps = shown.steps.length;
      while (steps.childElementCount > MAX_ROWS) steps.lastElementChild.remove();
      setText($("steps-note"), shown.steps.length > MAX_ROWS ? shown.steps.length + " steps, the newest " + MAX_ROWS + " shown" : shown.steps.length + " step(s)");
      const list = $("messages");
      if (full || shown.messages.length < rendered.messages) { list.replaceChildren(); rendered.messages = Math.max(0, shown.messages.length - MAX_ROWS); }
      for (let i = rendered.messages; i < shown.messages.length; i++) list.insertBefore(message(shown.messages[i]), list.firstChild);
      rendered.messages = shown.messages.length;
      while (list.childElementCount > MAX_ROWS) list.lastElementChild.remove();
      if (shown.finished && !replaying) player();
    }

    function message(event) {
      const item = el("li", "message " + event.event);
      const head = el("div", "head");
      head.append(el("span", "kind", event.event), " ", el("span", "name", event.state === null || event.state === undefined ? "(loading)" : pathText(pathOf(event) || [])),
        " ", el("span", "seq", "#" + event.seq));
      item.append(head);
      if (event.event === "feedback") {
        item.append(el("div", "type", event.type), el("pre", "text", JSON.stringify(event.feedback), MAX_TEXT));
      } else {
        item.append(el("div", "text", event.message, MAX_TEXT));
      }
      if (event.event === "error" && event.traceback) {
        const fold = el("details", "traceback");
        fold.append(el("summary", null, "traceback"), el("pre", null, event.traceback, MAX_TEXT * 4));
        item.append(fold);
      }
      return item;
    }

    function tick() {
      const since = $("since");
      if (model.finished) {
        setText(since, typeof model.finished.duration_s === "number" ? "run took " + seconds(model.finished.duration_s) : "");
        return;
      }
      const path = leaves(model.active)[0];
      const entered = path ? model.entered.get(key(path)) : null;
      setText(since, typeof entered === "number" && !replaying ? seconds(Math.max(0, Date.now() / 1000 - entered)) : "");
    }
    setInterval(tick, 1000);

    // The player: the same model and drawing, fed the events up to a seq.
    let playing = null;
    function player() {
      const bar = $("player");
      if (!bar.hidden) { sliderMax(); return; }
      bar.hidden = false;
      const slider = $("slider");
      sliderMax();
      slider.value = slider.max;
      position = Number(slider.max);
      setText($("position"), "end");
      slider.addEventListener("input", () => seek(Number(slider.value)));
      $("step").addEventListener("click", () => { stop(); seek(Math.min(Number(slider.max), position + 1)); });
      $("step-back").addEventListener("click", () => { stop(); seek(Math.max(0, position - 1)); });
      $("play").addEventListener("click", () => { if (playing) stop(); else play(); });
    }
    function sliderMax() { $("slider").max = String(events.length ? events[events.length - 1].seq : 0); }
    function seek(seq) {
      replaying = true;
      position = seq;
      model = newModel();
      for (const event of events) { if (event.seq > seq) break; apply(model, event); }
      $("slider").value = String(seq);
      setText($("position"), "event " + seq + " of " + $("slider").max);
      body.dataset.position = String(seq);
      draw(true);
    }
    function stop() { if (playing) clearTimeout(playing); playing = null; $("play").textContent = "play"; }
    function play() {
      if (position < 0 || position >= Number($("slider").max)) seek(0);
      $("play").textContent = "pause";
      const next = () => {
        const index = events.findIndex((e) => e.seq > position);
        if (index < 0) { stop(); return; }
        const now = events[index - 1], then = events[index];
        const speed = Number($("speed").value) || 1;
        const gap = now && typeof now.stamp === "number" && typeof then.stamp === "number" ? (then.stamp - now.stamp) * 1000 / speed : 0;
        playing = setTimeout(() => { seek(then.seq); next(); }, Math.min(2000, Math.max(30, gap)));
      };
      next();
    }

    function take(event) {
      if (typeof event.seq !== "number" || typeof event.event !== "string") return;
      if (events.length && event.seq <= events[events.length - 1].seq) {
        if (events.some((e) => e.seq === event.seq)) return;
        events.push(event);
        events.sort((a, b) => a.seq - b.seq); // a late arrival fills a gap
        if (!replaying) { model = newModel(); for (const e of events) apply(model, e); draw(true); }
        return;
      }
      events.push(event);
      if (replaying) { sliderMax(); return; }
      const before = model.started;
      apply(model, event);
      if (event.event === "started" && !before) diagram.mark(composites());
      schedule();
    }

    crumbs(opened, open, rootName());
    await drawn;
  }

  // -- the fleet page -----------------------------------------------------------------------
  async function fleetPage() {
    const cards = new Map(); // robot -> card
    const params = new URLSearchParams(location.search);
    const robotFilter = $("filter-robot"), machineFilter = $("filter-machine");
    const known = { robots: new Set(), machines: new Set() };

    function option(select, value, set) {
      if (set.has(value)) return;
      set.add(value);
      const item = el("option", null, value);
      item.value = value;
      const after = Array.from(select.options).slice(1).find((o) => o.value > value);
      select.insertBefore(item, after || null);
    }

    function filtered() {
      const robot = robotFilter.value, machine = machineFilter.value;
      for (const card of cards.values()) card.node.hidden = (robot && card.row.robot !== robot) || (machine && card.row.sm_id !== machine);
      const url = new URL(location.href);
      robot ? url.searchParams.set("robot", robot) : url.searchParams.delete("robot");
      machine ? url.searchParams.set("sm_id", machine) : url.searchParams.delete("sm_id");
      history.replaceState(null, "", url);
    }
    robotFilter.addEventListener("change", filtered);
    machineFilter.addEventListener("change", filtered);

    function card(row, heard) {
      let item = cards.get(row.robot);
      if (item && item.row.run_id !== row.run_id && item.row.started > row.started) return; // an older run
      if (!item) {
        const node = el("article", "card");
        node.dataset.robot = row.robot;
        const parts = {
          robot: el("h2", "robot"), machine: el("a", "machine"), run: el("a", "run-link"), state: el("div", "state"),
          since: el("div", "since"), result: el("span", "result"), silent: el("div", "silent"), strip: el("div", "strip"),
        };
        parts.silent.hidden = true;
        const top = el("div", "top");
        top.append(parts.robot, parts.result);
        const line = el("div", "line");
        line.append(parts.machine, " · ", parts.run);
        node.append(top, line, parts.state, parts.since, parts.silent, parts.strip);
        document.getElementById("cards").append(node);
        item = { node, parts, row, model: null, fetching: false, again: false, heard: null };
        cards.set(row.robot, item);
        option(robotFilter, row.robot, known.robots);
      }
      if (item.row.run_id !== row.run_id) { item.model = null; item.heard = null; }
      if (heard) item.heard = Date.now() / 1000;
      item.row = row;
      item.node.dataset.runId = row.run_id;
      option(machineFilter, row.sm_id, known.machines);
      setText(item.parts.robot, row.robot);
      setText(item.parts.machine, row.sm_id);
      item.parts.machine.href = "/machines/" + encodeURIComponent(row.sm_id);
      item.parts.run.textContent = "open run";
      item.parts.run.href = "/runs/" + encodeURIComponent(row.run_id);
      refresh(item);
      paint(item);
      $("empty").hidden = true;
      filtered();
    }

    async function refresh(item) {
      if (item.fetching) { item.again = true; return; }
      item.fetching = true;
      try {
        do {
          item.again = false;
          const row = item.row;
          if (!item.model) {
            item.model = newModel();
            const after = row.last_seq > 2000 ? row.last_seq - 200 : -1; // a long run: its recent past only
            if (after >= 0) {
              const started = await getJSON("/api/runs/" + encodeURIComponent(row.run_id) + "/events?after=-1&limit=1").catch(() => []);
              for (const e of (Array.isArray(started) ? started : []).slice(0, 1)) apply(item.model, e);
              // the steps before `after` are not read: the run's row says where it is
              if (typeof row.state === "string" && row.state) item.model.active = [row.state.split("/")];
            }
            item.after = after;
          }
          const from = Math.max(item.model.lastSeq, item.after);
          const fresh = await getJSON("/api/runs/" + encodeURIComponent(row.run_id) + "/events?after=" + from);
          for (const e of Array.isArray(fresh) ? fresh : []) if (e && typeof e === "object") apply(item.model, e);
          paint(item);
        } while (item.again);
      } catch (e) { /* the next change or tick tries again */ } finally { item.fetching = false; }
    }

    function paint(item) {
      const row = item.row, model = item.model, parts = item.parts;
      const finished = (model && model.finished) || (row.finished !== null && row.finished !== undefined ? { result: row.result, outcome: row.outcome } : null);
      const active = model && model.started && !finished ? leaves(model.active).map(pathText) : [];
      const running = active.length ? active.join(", ") : finished ? (row.state ? "ended in " + row.state : "ended") : (row.state || "–");
      setText(parts.state, running);
      parts.state.title = running;
      setText(parts.result, finished ? finished.result : "running");
      parts.result.className = "result " + (finished ? String(finished.result).toLowerCase() : "running");
      item.node.dataset.state = active.join(",");
      item.node.classList.toggle("finished", !!finished);
      const path = model && leaves(model.active)[0];
      const entered = path ? model.entered.get(key(path)) : null;
      const now = Date.now() / 1000;
      setText(parts.since, finished ? "outcome " + (finished.outcome === null || finished.outcome === undefined ? "none" : finished.outcome)
        : typeof entered === "number" ? "in it for " + seconds(Math.max(0, now - entered)) : "");
      const last = item.heard || row.last_stamp || (model && model.lastStamp);
      const quiet = !finished && typeof last === "number" ? now - last : 0;
      parts.silent.hidden = !(quiet > SILENT_S);
      if (quiet > SILENT_S) setText(parts.silent, "no events for " + Math.floor(quiet) + " s");
      item.node.classList.toggle("silent", quiet > SILENT_S);
      strip(parts.strip, model);
    }

    function strip(box, model) {
      // a small timeline: the last steps as blocks as wide as their durations
      if (!model) return;
      const steps = model.steps.slice(-24);
      if (box.dataset.count === String(model.steps.length)) return;
      box.dataset.count = String(model.steps.length);
      box.replaceChildren();
      const total = steps.reduce((sum, s) => sum + (typeof s.duration_s === "number" && s.duration_s > 0 ? s.duration_s : 0), 0) || 1;
      for (const step of steps) {
        const block = el("span", "block " + outcomeClass(step));
        block.style.flexGrow = String(Math.max(0.02, (typeof step.duration_s === "number" ? step.duration_s : 0) / total));
        block.title = clean(pathText(pathOf(step) || []) + " → " + (step.outcome === null ? "none" : step.outcome) + " (" + seconds(step.duration_s) + ")");
        box.append(block);
      }
    }

    function outcomeClass(step) {
      const o = typeof step.outcome === "string" ? step.outcome.toLowerCase() : "";
      if (!o) return "bad";
      if (/fail|error|abort|timeout|lost/.test(o)) return "bad";
      if (/retry|again|preempt/.test(o)) return "warn";
      return "good";
    }

    async function readRuns() {
      let rows = [];
      try { rows = await getJSON("/api/runs?limit=500"); } catch (e) { notice("The runs cannot be read: " + e.message); }
      if (!Array.isArray(rows)) rows = rows.runs || [];
      const newest = new Map();
      for (const row of rows) if (!newest.has(row.robot)) newest.set(row.robot, row);
      for (const row of Array.from(newest.values()).sort((a, b) => String(a.robot).localeCompare(String(b.robot)))) card(row);
      $("empty").hidden = cards.size > 0;
    }
    await readRuns();
    if (params.get("robot")) { option(robotFilter, params.get("robot"), known.robots); robotFilter.value = params.get("robot"); }
    if (params.get("sm_id")) { option(machineFilter, params.get("sm_id"), known.machines); machineFilter.value = params.get("sm_id"); }
    filtered();

    const waiting = new Map();
    stream("/api/stream", async (change) => {
      const row = change.run && typeof change.run === "object" ? change.run : null;
      if (row && typeof row.run_id === "string" && typeof row.robot === "string") { card(row, true); return; }
      const runId = change.run_id;
      if (typeof runId !== "string" || waiting.has(runId)) return;
      waiting.set(runId, true);
      try { card(await getJSON("/api/runs/" + encodeURIComponent(runId)), true); } catch (e) { /* gone */ } finally { waiting.delete(runId); }
    }, (open) => {
      liveBadge(open);
      // The fleet stream has no replay: a change the monitor took after the runs were read and
      // before the stream was subscribed (or while it reconnected) is read now, once it is open.
      if (open) readRuns();
    });
    setInterval(() => { for (const item of cards.values()) paint(item); }, 1000);
  }

  // -- the statistics page ------------------------------------------------------------------
  async function machinePage() {
    const smId = decodeURIComponent(location.pathname.replace(/^\/machines\//, ""));
    setText($("machine-title"), smId);
    const diagram = new Diagram($("diagram"), () => {});
    tools(diagram);
    let stats;
    try { stats = await getJSON("/api/machines/" + encodeURIComponent(smId) + "/stats"); } catch (e) { notice("No statistics for " + clean(smId) + ": " + e.message); return; }
    const ended = Object.values(stats.results || {}).reduce((sum, n) => sum + n, 0);
    const results = Object.entries(stats.results || {}).map(([r, n]) => n + " " + r)
      .concat(stats.runs > ended ? [(stats.runs - ended) + " unfinished"] : []).join(", ");
    setText($("totals"), stats.runs + " stored run(s)" + (results ? ": " + results : ""));
    const taken = new Map();
    for (const t of stats.transitions) taken.set(pathText(t.path) + "\u0000" + t.name, t.taken);
    const longest = Math.max(1e-9, ...stats.states.map((s) => (s.duration_s ? s.duration_s.max : 0)));
    const rows = $("states");
    for (const state of stats.states) {
      const tr = el("tr");
      tr.dataset.state = state.name;
      const outcomes = el("td", "outcomes");
      for (const o of state.outcomes) outcomes.append(el("span", "chip", (o.outcome === null ? "(none)" : o.outcome) + " " + o.count), " ");
      const box = el("td", "box");
      const d = state.duration_s;
      if (d) {
        const plot = el("div", "boxplot");
        plot.title = "min " + seconds(d.min) + ", q1 " + seconds(d.q1) + ", median " + seconds(d.median) + ", q3 " + seconds(d.q3) + ", max " + seconds(d.max);
        const part = (cls, from, to) => {
          const span = el("span", cls);
          span.style.left = (100 * from / longest).toFixed(2) + "%";
          span.style.width = Math.max(0.4, 100 * (to - from) / longest).toFixed(2) + "%";
          plot.append(span);
        };
        part("whisker", d.min, d.max);
        part("quartiles", d.q1, d.q3);
        part("median", d.median, d.median);
        box.append(plot);
      }
      tr.append(el("td", "name", state.name), el("td", "num", String(state.entries)), outcomes, box,
        el("td", "num", d ? seconds(d.median) : ""), el("td", "num", d ? seconds(d.p90) : ""));
      rows.append(tr);
    }
    const list = $("transitions");
    for (const t of stats.transitions) {
      const tr = el("tr", t.taken ? "taken" : "never");
      tr.append(el("td", "name", pathText(t.path)), el("td", "outcome", t.name), el("td", "name", t.target === null ? "?" : t.target),
        el("td", "num", t.taken ? String(t.taken) : "never"));
      list.append(tr);
    }
    try {
      if (await drawInto(diagram, "/api/runs/" + encodeURIComponent(stats.run_id) + "/diagram.svg", [])) diagram.coverage(taken);
    } catch (e) { notice("The diagram could not be shown: " + e.message); }
    document.body.dataset.ready = "true";
  }

  const pages = { run: runPage, fleet: fleetPage, machine: machinePage };
  const start = pages[document.body.dataset.page];
  if (start) start().catch((e) => notice("The page failed: " + e.message));
})();
