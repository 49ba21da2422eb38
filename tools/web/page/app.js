// The page of `umwelt web` (docs/web.md). It reads the gateway's JSON and
// Server-Sent Events, whose data are protobuf's JSON mapping of
// proto/umwelt/v1 (StreamTicksResponse: keyframe, tick, end), plus the
// gateway's own "meter" (window counts), "trace" (the ticks before a
// keyframe, for the trace strip) and "chunk" events.
//
// The world is applied as messages arrive (cheap: a tick moves bodies and
// food), and the canvas is redrawn from it at most 30 times a second in
// requestAnimationFrame, so drawing never falls behind the ticks. A watch
// token lives in this page's memory only: it is sent in an Authorization
// header, never in a URL.
'use strict';
(() => {
  const $ = (id) => document.getElementById(id);
  const FRAME_MS = 1000 / 30;
  const TRAIL = 24;
  const CHUNK = 500;
  const COLORS = {wall: [52, 60, 74], free: [246, 244, 238], food: [46, 160, 67]};
  const rgb = (c, a) => (a === undefined ? `rgb(${c[0]},${c[1]},${c[2]})`
                                         : `rgba(${c[0]},${c[1]},${c[2]},${a})`);
  const num = (v) => (v === undefined || v === null ? 0 : Number(v));

  // ---- stable colours: agent-N always gets the same hue ------------------
  const colorCache = new Map();
  function colorOf(agentId) {
    let c = colorCache.get(agentId);
    if (c) return c;
    const m = /(\d+)$/.exec(agentId);
    let n = m ? parseInt(m[1], 10) : 0;
    if (!m) for (const ch of agentId) n = (n * 31 + ch.charCodeAt(0)) >>> 0;
    const h = ((n - 1) * 137.508 + 210) % 360;
    c = hslToRgb(h, 0.72, n % 2 ? 0.46 : 0.4);
    colorCache.set(agentId, c);
    return c;
  }
  function hslToRgb(h, s, l) {
    const k = (n) => (n + h / 30) % 12;
    const a = s * Math.min(l, 1 - l);
    const f = (n) => l - a * Math.max(-1, Math.min(k(n) - 3, Math.min(9 - k(n), 1)));
    return [Math.round(255 * f(0)), Math.round(255 * f(8)), Math.round(255 * f(4))];
  }

  // ---- the world as the ticks leave it (client/world_view.h in JS) -------
  class World {
    constructor() { this.clear(); }
    clear() {
      this.synced = false;
      this.sessionId = '';
      this.tick = 0;
      this.status = 'EPISODE_STATUS_UNSPECIFIED';
      this.width = 0;
      this.height = 0;
      this.walls = new Uint8Array(0);
      this.food = new Uint8Array(0);
      this.foodCells = new Set();
      this.bodies = new Map();
      this.trails = new Map();
      this.mazeText = '';
      this.mazeVersion = 0;
      this.foodVersion = 0;
      this.keyframeTick = null;
      this.gaps = 0;
    }
    // `keepTrails`: the keyframe continues the ticks already shown.
    reset(k, keepTrails) {
      const width = num(k.width), height = num(k.height);
      if (k.mazeText !== this.mazeText || width !== this.width || height !== this.height) {
        const walls = new Uint8Array(width * height);
        const rows = (k.mazeText || '').split('\n').filter((r) => r.length && r[0] !== ';');
        for (let y = 0; y < height; y++) {
          const row = rows[y] || '';
          for (let x = 0; x < width; x++) walls[y * width + x] = row[x] === '#' ? 1 : 0;
        }
        this.walls = walls;
        this.width = width;
        this.height = height;
        this.mazeText = k.mazeText || '';
        this.mazeVersion++;
      }
      this.food = new Uint8Array(width * height);
      this.foodCells = new Set();
      for (const p of k.food || []) this.setFood(num(p.x), num(p.y), true);
      this.foodVersion++;
      const old = this.trails;
      this.bodies = new Map();
      this.trails = new Map();
      for (const b of k.bodies || []) {
        const pos = b.position || {};
        this.bodies.set(b.agentId, {
          id: b.agentId, x: num(pos.x), y: num(pos.y),
          heading: b.heading || 'HEADING_EAST', active: !!b.active,
          score: b.score || {}, spec: b.spec || {},
        });
        this.trails.set(b.agentId, keepTrails && old.has(b.agentId) ? old.get(b.agentId) : []);
      }
      this.sessionId = k.sessionId || '';
      this.tick = num(k.tick);
      this.keyframeTick = this.tick;
      this.status = k.status || this.status;
      this.synced = true;
    }
    setFood(x, y, on) {
      if (x < 0 || y < 0 || x >= this.width || y >= this.height) return;
      const i = y * this.width + x;
      this.food[i] = on ? 1 : 0;
      if (on) this.foodCells.add(i); else this.foodCells.delete(i);
    }
    // Tick t: S_t -> S_{t+1}. False for a repeat.
    apply(t) {
      if (!this.synced) return false;
      const n = num(t.tick);
      if (n < this.tick) return false;
      if (n > this.tick) this.gaps++;
      const seen = new Set();
      for (const e of t.events || []) {
        let b = this.bodies.get(e.agentId);
        if (!b) {
          b = {id: e.agentId, score: {}, spec: {}};
          this.bodies.set(e.agentId, b);
          this.trails.set(e.agentId, []);
        }
        const pos = e.position || {};
        b.x = num(pos.x);
        b.y = num(pos.y);
        b.heading = e.heading || b.heading || 'HEADING_EAST';
        b.active = true;
        b.event = e;
        seen.add(e.agentId);
        const trail = this.trails.get(e.agentId);
        const last = trail[trail.length - 1];
        if (!last || last[0] !== b.x || last[1] !== b.y) {
          trail.push([b.x, b.y]);
          if (trail.length > TRAIL) trail.shift();
        }
      }
      for (const b of this.bodies.values()) if (!seen.has(b.id)) b.active = false;
      for (const p of t.foodEaten || []) this.setFood(num(p.x), num(p.y), false);
      for (const p of t.foodAdded || []) this.setFood(num(p.x), num(p.y), true);
      this.foodVersion++;
      for (const s of t.scores || []) {
        const b = this.bodies.get(s.agentId);
        if (b) b.score = s;
      }
      this.status = t.status || this.status;
      this.tick = n + 1;
      return true;
    }
  }

  // ---- the gateway's window counts ---------------------------------------
  class Meter {
    constructor() { this.clear(); }
    clear() {
      this.agents = [];
      this.windows = new Map();
      this.negative = new Map();
      this.window = 50;
      this.since = 0;
      this.tick = 0;
      this.version = 0;
    }
    apply(m) {
      if (m.reset) this.windows = new Map();
      this.agents = m.agents || [];
      this.window = num(m.window) || 50;
      this.since = num(m.since);
      this.tick = num(m.tick);
      (m.negativeValence || []).forEach((v, i) => this.negative.set(this.agents[i], num(v)));
      for (const w of m.windows || []) this.windows.set(num(w.index), w);
      this.version++;
    }
  }

  // ---- the enaction trace of the selected agent ---------------------------
  // What the strip draws of each tick: per agent its experiment, result and
  // annotation (Experiment.annotation: the intention the agent announced).
  const STRIP = 100;  // ticks, one column each (the gateway's kTraceTicks)
  class Trace {
    constructor() { this.clear(); }
    clear() { this.ticks = new Map(); this.newest = -1; this.version = 0; }
    add(t) {
      const n = num(t.tick);
      const byAgent = new Map();
      for (const e of t.events || []) {
        byAgent.set(e.agentId, {experiment: e.experiment || '', success: !!e.success,
                                idle: !!e.idle, annotation: e.annotation || null});
      }
      this.ticks.set(n, byAgent);
      if (n > this.newest) this.newest = n;
      if (this.ticks.size > 3 * STRIP) {
        for (const k of [...this.ticks.keys()]) if (k <= this.newest - 2 * STRIP) this.ticks.delete(k);
      }
      this.version++;
    }
    // A "trace" event: the ticks before a keyframe.
    load(d) { for (const t of d.ticks || []) this.add(t); }
    entry(tick, agent) {
      const m = this.ticks.get(tick);
      return m ? m.get(agent) || null : null;
    }
  }
  // The letters of the EL memory's primitive names (agents/el/memory.h,
  // Memory::Label), for short labels and to tell an unexpected result.
  const PRIMITIVES = {step_ok: 'S', step_fail: 'B', turn_left: 'L', turn_left_fail: 'l',
                      turn_right: 'R', turn_right_fail: 'r'};
  const primitivesOf = (text) => {
    const tokens = (text || '').split(/[<> ]+/).filter((t) => t);
    return tokens.length && tokens.every((t) => t in PRIMITIVES) ? tokens : [];
  };
  const shortLabel = (text) => (primitivesOf(text).length
    ? text.replace(/[a-z_]+/g, (t) => PRIMITIVES[t]).replace(/ /g, '') : text);
  const enactedName = (e) => {
    if (e.experiment === 'EXPERIMENT_TYPE_STEP') return e.success ? 'step_ok' : 'step_fail';
    const turn = e.experiment === 'EXPERIMENT_TYPE_TURN_LEFT' ? 'turn_left' : 'turn_right';
    return e.success ? turn : turn + '_fail';
  };
  const annotated = (a, name) => {
    for (const v of (a && a.values) || []) if (v.name === name) return num(v.value);
    return null;
  };

  // The strip: the last STRIP ticks up to the state shown, newest on the
  // right (trace_plot.cc draws the same for `umwelt trace`).
  const GLYPH = {EXPERIMENT_TYPE_STEP: '#1f4e99', EXPERIMENT_TYPE_TURN_LEFT: '#0f8a7e',
                 EXPERIMENT_TYPE_TURN_RIGHT: '#7b3fb5'};
  // Pixels: a column; from the top, the brackets' line (their labels above
  // it, every other one raised), the glyphs' centre, the valence baseline
  // and the longest bar.
  const COL = 12, BRACKET_Y = 30, GLYPH_Y = 48, BASE_Y = 80, BAR = 16;
  const LABEL_Y = BRACKET_Y - 4, RAISE = 11;
  class Strip {
    constructor(canvas) {
      this.canvas = canvas;
      this.ctx = canvas.getContext('2d');
      this.shown = {agent: null, first: 0, last: -1, columns: 0, annotated: 0, brackets: 0, drawnTick: null};
    }
    valence(e, valences) {
      if (e.idle || !e.experiment) return 0;
      if (e.experiment === 'EXPERIMENT_TYPE_STEP') return e.success ? valences.stepOk : valences.stepFail;
      return e.experiment === 'EXPERIMENT_TYPE_TURN_LEFT' ? valences.turnLeft : valences.turnRight;
    }
    glyph(ctx, e, x) {
      const w = 4, h = 7;
      ctx.beginPath();
      if (e.experiment === 'EXPERIMENT_TYPE_STEP') {
        ctx.moveTo(x - w, GLYPH_Y + h); ctx.lineTo(x + w, GLYPH_Y + h); ctx.lineTo(x, GLYPH_Y - h);
      } else {
        const d = e.experiment === 'EXPERIMENT_TYPE_TURN_LEFT' ? -1 : 1;
        ctx.moveTo(x - d * w, GLYPH_Y - h); ctx.lineTo(x - d * w, GLYPH_Y + h); ctx.lineTo(x + d * w, GLYPH_Y);
      }
      ctx.closePath();
      const c = GLYPH[e.experiment] || '#1f4e99';
      if (e.success) { ctx.fillStyle = c; ctx.fill(); }
      ctx.strokeStyle = c;
      ctx.lineWidth = 1.2;
      ctx.stroke();
    }
    // Runs of consecutive ticks of one intention: same text, step + 1.
    intentions(entries, first) {
      const out = [];
      let open = null;
      entries.forEach((e, i) => {
        const a = e && !e.idle ? e.annotation : null;
        const step = annotated(a, 'step'), length = annotated(a, 'length');
        if (step === null || length === null) { open = null; return; }
        const plan = primitivesOf(a.text);
        const expected = plan.length !== length || plan[step] === enactedName(e);
        const completed = step + 1 >= length;
        if (open && step > 0 && open.step + 1 === step && open.text === (a.text || '')) {
          open.last = i; open.step = step; open.completed = completed;
          open.expected = open.expected && expected;
          return;
        }
        open = {first: i, last: i, step, text: a.text || '', started: step === 0, completed,
                expected, random: annotated(a, 'random') === 1, tick: first + i};
        out.push(open);
      });
      return out;
    }
    draw(trace, world, agent, valences) {
      const ctx = this.ctx, W = this.canvas.width, H = this.canvas.height;
      ctx.clearRect(0, 0, W, H);
      ctx.fillStyle = '#ffffff';
      ctx.fillRect(0, 0, W, H);
      const last = world.tick - 1, first = Math.max(0, last - STRIP + 1);
      const entries = [];
      for (let t = first; t <= last; t++) entries.push(agent ? trace.entry(t, agent) : null);
      const scale = Math.max(1e-9, Math.abs(valences.stepOk), Math.abs(valences.stepFail),
                             Math.abs(valences.turnLeft), Math.abs(valences.turnRight));
      ctx.strokeStyle = '#c8ccd4';
      ctx.lineWidth = 1;
      ctx.beginPath(); ctx.moveTo(0, BASE_Y + 0.5); ctx.lineTo(W, BASE_Y + 0.5); ctx.stroke();
      let columns = 0, notes = 0;
      entries.forEach((e, i) => {
        const x = 4 + i * COL + COL / 2;
        if (!e) return;
        columns++;
        if (e.annotation) notes++;
        if (e.idle || !e.experiment) {
          ctx.fillStyle = '#999999';
          ctx.fillRect(x - 3, GLYPH_Y - 1, 6, 2);
          return;
        }
        this.glyph(ctx, e, x);
        const h = BAR * this.valence(e, valences) / scale;
        ctx.fillStyle = h >= 0 ? '#2ea043' : '#d1242f';
        ctx.fillRect(x - 3, h >= 0 ? BASE_Y - h : BASE_Y, 6, Math.max(1.5, Math.abs(h)));
      });
      const brackets = this.intentions(entries, first);
      ctx.font = '9px system-ui, "DejaVu Sans", sans-serif';
      ctx.textAlign = 'center';
      brackets.forEach((b, n) => {
        const x0 = 4 + b.first * COL + 1, x1 = 4 + (b.last + 1) * COL - 1;
        // Still being enacted at the newest tick, so far as intended.
        const going = !b.completed && b.expected && b.last === entries.length - 1;
        const asIntended = b.completed && b.expected;
        ctx.strokeStyle = b.random ? '#d97706' : '#333333';
        ctx.lineWidth = 1.5;
        ctx.setLineDash(asIntended || going ? [] : [3, 2]);
        ctx.beginPath();
        ctx.moveTo(x0, BRACKET_Y); ctx.lineTo(x1, BRACKET_Y);
        if (b.started) { ctx.moveTo(x0, BRACKET_Y); ctx.lineTo(x0, BRACKET_Y + 5); }
        if (b.completed) { ctx.moveTo(x1, BRACKET_Y); ctx.lineTo(x1, BRACKET_Y + 5); }
        ctx.stroke();
        ctx.setLineDash([]);
        // Neighbours' labels alternate in height: one may reach a column
        // past each end of its bracket.
        const text = shortLabel(b.text);
        if (text && ctx.measureText(text).width <= x1 - x0 + 2 * COL) {
          ctx.fillStyle = '#333333';
          ctx.fillText(text, (x0 + x1) / 2, LABEL_Y - (n % 2 ? RAISE : 0));
        }
      });
      this.shown = {agent, first, last, columns, annotated: notes, brackets: brackets.length,
                    drawnTick: world.tick};
      $('trace-note').textContent = agent
        ? `ticks ${first}–${last}` + (columns && !notes ? ' (this agent sends no annotations: no brackets)' : '')
        : '';
    }
  }

  // ---- drawing ------------------------------------------------------------
  class Renderer {
    constructor(canvas) {
      this.canvas = canvas;
      this.ctx = canvas.getContext('2d');
      this.base = document.createElement('canvas');
      this.foodLayer = document.createElement('canvas');
      this.mazeVersion = -1;
      this.foodVersion = -1;
      this.cell = 1;
      this.drawnTick = null;
      this.frames = [];
      this.drawMs = 0;
      this.count = 0;
    }
    layout(world) {
      const stage = this.canvas.parentElement;
      const maxW = Math.max(200, Math.min(stage.clientWidth - 360, 900));
      const maxH = Math.max(200, Math.min(window.innerHeight * 0.72, 900));
      let cell = Math.min(maxW / world.width, maxH / world.height);
      if (cell >= 1) cell = Math.floor(cell);
      cell = Math.min(cell, 64);
      const w = Math.max(1, Math.round(world.width * cell));
      const h = Math.max(1, Math.round(world.height * cell));
      if (this.canvas.width !== w || this.canvas.height !== h) {
        this.canvas.width = w;
        this.canvas.height = h;
      }
      this.cell = cell;
    }
    rebuildBase(world) {
      const {width, height} = world;
      this.base.width = width;
      this.base.height = height;
      const bctx = this.base.getContext('2d');
      const img = bctx.createImageData(width, height);
      for (let i = 0; i < width * height; i++) {
        const c = world.walls[i] ? COLORS.wall : COLORS.free;
        img.data[4 * i] = c[0];
        img.data[4 * i + 1] = c[1];
        img.data[4 * i + 2] = c[2];
        img.data[4 * i + 3] = 255;
      }
      bctx.putImageData(img, 0, 0);
      this.foodLayer.width = width;
      this.foodLayer.height = height;
      this.foodImage = this.foodLayer.getContext('2d').createImageData(width, height);
      this.mazeVersion = world.mazeVersion;
      this.foodVersion = -1;
    }
    rebuildFood(world) {
      const d = this.foodImage.data;
      d.fill(0);
      for (const i of world.foodCells) {
        d[4 * i] = COLORS.food[0];
        d[4 * i + 1] = COLORS.food[1];
        d[4 * i + 2] = COLORS.food[2];
        d[4 * i + 3] = 255;
      }
      this.foodLayer.getContext('2d').putImageData(this.foodImage, 0, 0);
      this.foodVersion = world.foodVersion;
    }
    draw(world) {
      const t0 = performance.now();
      const ctx = this.ctx;
      if (!world.synced) return;
      this.layout(world);
      if (this.mazeVersion !== world.mazeVersion) this.rebuildBase(world);
      const cs = this.cell;
      ctx.imageSmoothingEnabled = false;
      ctx.drawImage(this.base, 0, 0, world.width * cs, world.height * cs);
      if (cs >= 12) {
        ctx.strokeStyle = 'rgba(0,0,0,0.06)';
        ctx.lineWidth = 1;
        ctx.beginPath();
        for (let x = 1; x < world.width; x++) { ctx.moveTo(x * cs + 0.5, 0); ctx.lineTo(x * cs + 0.5, world.height * cs); }
        for (let y = 1; y < world.height; y++) { ctx.moveTo(0, y * cs + 0.5); ctx.lineTo(world.width * cs, y * cs + 0.5); }
        ctx.stroke();
      }
      // Trails, then food, then bodies: the centre of a cell shows what is
      // on it.
      const dot = Math.max(1, cs * 0.3);
      for (const [id, trail] of world.trails) {
        const b = world.bodies.get(id);
        if (!b || !b.active) continue;
        const c = colorOf(id);
        for (let i = 0; i < trail.length - 1; i++) {
          ctx.fillStyle = rgb(c, 0.12 + 0.4 * (i / trail.length));
          const [x, y] = trail[i];
          ctx.fillRect((x + 0.5) * cs - dot / 2, (y + 0.5) * cs - dot / 2, dot, dot);
        }
      }
      if (cs >= 6) {
        ctx.fillStyle = rgb(COLORS.food);
        ctx.beginPath();
        for (const i of world.foodCells) {
          const x = i % world.width, y = (i - x) / world.width;
          ctx.moveTo((x + 0.5) * cs + cs * 0.28, (y + 0.5) * cs);
          ctx.arc((x + 0.5) * cs, (y + 0.5) * cs, cs * 0.28, 0, 2 * Math.PI);
        }
        ctx.fill();
      } else {
        if (this.foodVersion !== world.foodVersion) this.rebuildFood(world);
        ctx.drawImage(this.foodLayer, 0, 0, world.width * cs, world.height * cs);
      }
      for (const b of world.bodies.values()) {
        if (!b.active) continue;
        const c = colorOf(b.id);
        ctx.fillStyle = rgb(c);
        if (cs < 6) {
          ctx.fillRect(b.x * cs, b.y * cs, Math.max(1, cs), Math.max(1, cs));
          continue;
        }
        const [dx, dy] = {HEADING_NORTH: [0, -1], HEADING_SOUTH: [0, 1], HEADING_WEST: [-1, 0]}[b.heading] || [1, 0];
        const cx = (b.x + 0.5) * cs, cy = (b.y + 0.5) * cs;
        ctx.beginPath();
        ctx.moveTo(cx + dx * cs * 0.42, cy + dy * cs * 0.42);
        ctx.lineTo(cx - dx * cs * 0.34 - dy * cs * 0.36, cy - dy * cs * 0.34 + dx * cs * 0.36);
        ctx.lineTo(cx - dx * cs * 0.34 + dy * cs * 0.36, cy - dy * cs * 0.34 - dx * cs * 0.36);
        ctx.closePath();
        ctx.fill();
        ctx.strokeStyle = 'rgba(0,0,0,0.55)';
        ctx.lineWidth = Math.max(1, cs / 24);
        ctx.stroke();
      }
      this.drawnTick = world.tick;
      const now = performance.now();
      this.drawMs = 0.9 * this.drawMs + 0.1 * (now - t0);
      this.count++;
      this.frames.push(now);
      while (this.frames.length && this.frames[0] < now - 1000) this.frames.shift();
    }
    fps() { return this.frames.length; }
    centre(x, y) {
      return [Math.floor((x + 0.5) * this.cell), Math.floor((y + 0.5) * this.cell)];
    }
  }

  // ---- charts (uPlot) ----------------------------------------------------
  class Charts {
    constructor() { this.agents = ''; this.food = null; this.negative = null; this.shown = -1; }
    make(el, agents, title) {
      el.textContent = '';
      const width = Math.max(300, el.clientWidth || 420);
      const series = [{label: 'tick'}].concat(agents.map((a) => ({
        label: a, stroke: rgb(colorOf(a)), width: 1.5, points: {show: false},
      })));
      return new uPlot({
        width, height: 200, series, title: '',
        scales: {x: {time: false}},
        legend: {show: agents.length <= 12},
        axes: [{label: 'tick (window start)'}, {label: title}],
      }, [[]].concat(agents.map(() => [])), el);
    }
    update(meter, force) {
      if (typeof uPlot === 'undefined') return;
      if (!force && this.shown === meter.version) return;
      const key = meter.agents.join(',');
      if (key !== this.agents || !this.food) {
        if (this.food) { this.food.destroy(); this.negative.destroy(); }
        this.food = this.make($('chart-food'), meter.agents, 'food');
        this.negative = this.make($('chart-negative'), meter.agents, 'negative valences');
        this.agents = key;
      }
      const indices = [...meter.windows.keys()].sort((a, b) => a - b);
      const xs = indices.map((k) => k * meter.window);
      const food = [xs], negative = [xs];
      meter.agents.forEach((_, a) => {
        food.push(indices.map((k) => num((meter.windows.get(k).food || [])[a])));
        negative.push(indices.map((k) => num((meter.windows.get(k).negativeValence || [])[a])));
      });
      this.food.setData(food);
      this.negative.setData(negative);
      this.shown = meter.version;
    }
    clear() {
      if (this.food) { this.food.destroy(); this.negative.destroy(); }
      this.food = this.negative = null;
      this.agents = '';
      this.shown = -1;
    }
  }

  // ---- HTTP ----------------------------------------------------------------
  class HttpError extends Error {
    constructor(status, code, message) {
      super(message || `HTTP ${status}`);
      this.status = status;
      this.code = code || '';
    }
  }
  async function getJson(path, token) {
    const headers = token ? {Authorization: 'Bearer ' + token} : {};
    const res = await fetch(path, {headers, cache: 'no-store'});
    const body = await res.json().catch(() => ({}));
    if (!res.ok) throw new HttpError(res.status, body.code, body.message);
    return body;
  }
  // Reads a text/event-stream body, calling onEvent(name, data) per event.
  async function readEvents(path, token, signal, onEvent) {
    const headers = token ? {Authorization: 'Bearer ' + token} : {};
    const res = await fetch(path, {headers, signal, cache: 'no-store'});
    if (!res.ok) {
      const body = await res.json().catch(() => ({}));
      throw new HttpError(res.status, body.code, body.message);
    }
    const reader = res.body.pipeThrough(new TextDecoderStream()).getReader();
    let buf = '';
    for (;;) {
      const {value, done} = await reader.read();
      if (done) return;
      buf += value;
      let start = 0, end;
      while ((end = buf.indexOf('\n\n', start)) >= 0) {
        const block = buf.slice(start, end);
        start = end + 2;
        let name = 'message', data = '';
        for (const line of block.split('\n')) {
          if (line.startsWith('event: ')) name = line.slice(7);
          else if (line.startsWith('data: ')) data += line.slice(6);
        }
        if (data) onEvent(name, JSON.parse(data));
      }
      buf = buf.slice(start);
    }
  }

  // ---- the view of one session or recording ------------------------------
  const world = new World();
  const meter = new Meter();
  const renderer = new Renderer($('maze'));
  const charts = new Charts();
  const trace = new Trace();
  const strip = new Strip($('trace'));
  let selectedAgent = null;  // whose trace the strip shows
  let stripVersion = -1;
  let current = null;      // the active LiveView or ReplayView
  let dirty = false;
  let credit = 1;
  let lastFrame = null;
  let lastTable = 0;
  let gateway = {};
  const stats = {events: 0, keyframes: 0, ticks: 0, errors: 0, tableMs: 0, chartMs: 0, stripMs: 0};
  // Averages of how long the page's periodic work takes, for tests/web.
  const timed = (key, fn) => {
    const t0 = performance.now();
    fn();
    stats[key] = 0.9 * stats[key] + 0.1 * (performance.now() - t0);
  };

  function banner(text, isError) {
    const b = $('banner');
    b.hidden = !text;
    b.textContent = text || '';
    b.className = isError ? 'banner error' : 'banner';
  }
  function setStatus(status, ended) {
    const s = $('status');
    s.textContent = (status || '').replace('EPISODE_STATUS_', '');
    s.className = 'status' + (ended ? ' ended' : status === 'EPISODE_STATUS_RUNNING' ? ' running' : '');
  }

  function handleEvent(name, data, opts) {
    stats.events++;
    if (name === 'keyframe') {
      stats.keyframes++;
      world.reset(data.keyframe, opts && opts.keepTrails);
    } else if (name === 'tick') {
      if (world.apply(data.tick)) stats.ticks++;
      trace.add(data.tick);
    } else if (name === 'meter') {
      meter.apply(data);
    } else if (name === 'trace') {
      trace.load(data);
    }
    dirty = true;
  }

  function updateTable(force) {
    const now = performance.now();
    if (!force && now - lastTable < 100) return;
    lastTable = now;
    $('tick').textContent = String(world.tick);
    const tbody = $('agents').tBodies[0];
    const ids = [...world.bodies.keys()];
    if (tbody.rows.length !== ids.length || ids.some((id, i) => tbody.rows[i].dataset.agent !== id)) {
      tbody.textContent = '';
      for (const id of ids) {
        const tr = tbody.insertRow();
        tr.dataset.agent = id;
        tr.title = 'show this agent\'s enaction trace';
        tr.onclick = () => selectAgent(id);
        tr.insertCell().innerHTML = `<span class="swatch" style="background:${rgb(colorOf(id))}"></span>`;
        tr.insertCell().textContent = id;
        for (const f of ['food', 'bumps', 'negativeValence', 'reward']) {
          const td = tr.insertCell();
          td.className = 'num';
          td.dataset.field = f;
        }
      }
    }
    ids.forEach((id, i) => {
      const b = world.bodies.get(id);
      const cells = tbody.rows[i].cells;
      cells[1].textContent = id + (b.active ? '' : ' (left)');
      cells[2].textContent = String(num(b.score.food));
      cells[3].textContent = String(num(b.score.bumps));
      cells[4].textContent = meter.negative.has(id) ? String(meter.negative.get(id)) : '';
      const r = num(b.score.reward);
      cells[5].textContent = Number.isInteger(r) ? String(r) : r.toFixed(2);
    });
    syncAgentChoice(ids);
    for (const tr of tbody.rows) tr.classList.toggle('selected', tr.dataset.agent === selectedAgent);
    $('meter-note').textContent = meter.agents.length
      ? `windows of ${meter.window} ticks` + (meter.since > 0 ? `; counted from tick ${meter.since}` : '')
      : '';
    $('fps').textContent = `${renderer.fps()} frames/s, ${renderer.drawMs.toFixed(1)} ms per frame`;
    if (current && current.onTable) current.onTable();
  }

  // The trace strip's agent: the one chosen, else the first.
  function syncAgentChoice(ids) {
    $('trace-panel').hidden = ids.length === 0;
    if (!ids.includes(selectedAgent)) selectedAgent = ids.length ? ids[0] : null;
    const select = $('trace-agent');
    if (select.options.length !== ids.length || ids.some((id, i) => select.options[i].value !== id)) {
      select.textContent = '';
      for (const id of ids) {
        const o = document.createElement('option');
        o.value = id;
        o.textContent = id;
        select.appendChild(o);
      }
    }
    if (selectedAgent !== null && select.value !== selectedAgent) select.value = selectedAgent;
  }
  function selectAgent(id) {
    selectedAgent = id;
    stripVersion = -1;
    dirty = true;
  }
  $('trace-agent').onchange = () => selectAgent($('trace-agent').value);
  function drawStrip(force) {
    if (!world.synced) return;
    const key = `${trace.version}/${world.tick}/${selectedAgent}`;
    if (!force && key === stripVersion) return;
    strip.draw(trace, world, selectedAgent, gateway.valences || PAPER_VALENCES);
    stripVersion = key;
  }
  const PAPER_VALENCES = {stepOk: 10, stepFail: -1, turnLeft: -0.3, turnRight: -0.3};

  function drawNow() {
    renderer.draw(world);
    drawStrip(true);
    updateTable(true);
    charts.update(meter, false);
    dirty = false;
  }

  let lastCharts = 0;
  const animationFrames = [];
  function frame(now) {
    requestAnimationFrame(frame);
    animationFrames.push(now);
    while (animationFrames[0] < now - 1000) animationFrames.shift();
    if (current && current.onFrame) current.onFrame(now);
    // At most 30 frames a second, whatever rate the browser gives animation
    // frames at (60 Hz: every other one; fewer on a busy machine: as many
    // as fit): a frame's worth of credit accrues every 1/30 s, at most one
    // frame's worth is saved up, and a frame drawn spends it.
    if (lastFrame !== null) credit = Math.min(1, credit + (now - lastFrame) / FRAME_MS);
    lastFrame = now;
    if (!dirty || credit < 0.98) return;
    credit -= 1;
    dirty = false;
    renderer.draw(world);
    timed('stripMs', () => drawStrip(false));
    timed('tableMs', () => updateTable(false));
    // Charts of many agents cost more to redraw: less often.
    if (now - lastCharts > (meter.agents.length > 16 ? 1000 : 500)) {
      lastCharts = now;
      timed('chartMs', () => charts.update(meter, false));
    }
  }
  requestAnimationFrame(frame);

  // A live session: one stream from the gateway, reopened if it breaks.
  class LiveView {
    constructor(id) {
      this.id = id;
      this.kind = 'session';
      this.token = '';
      this.ended = false;
      this.endMessage = '';
      this.abort = new AbortController();
      this.info = null;
    }
    async start() {
      $('view-title').textContent = `Session ${this.id}`;
      try {
        this.info = await getJson(`/api/sessions/${encodeURIComponent(this.id)}`);
      } catch (e) {
        banner(`Cannot show session ${this.id}: ${e.message}`, true);
        return;
      }
      this.describe();
      const needsToken = this.info.config && this.info.config.watchAccess === 'WATCH_ACCESS_TOKEN';
      if (needsToken && !gateway.gatewayToken && !this.token) {
        this.askToken('');
        return;
      }
      this.connect();
    }
    describe() {
      const c = this.info.config || {};
      $('view-title').textContent = `Session ${this.id}` + (c.name ? ` — ${c.name}` : '');
      $('tick-limit').textContent = c.tickLimit ? ` / ${c.tickLimit}` : '';
      setStatus(this.info.status, this.ended);
    }
    askToken(error) {
      const form = $('token-form');
      form.hidden = false;
      $('token-error').textContent = error;
      $('token').focus();
      form.onsubmit = (ev) => {
        ev.preventDefault();
        this.token = $('token').value.trim();
        $('token').value = '';
        form.hidden = true;
        this.connect();
      };
    }
    async connect() {
      let delay = 500;
      while (!this.ended && !this.abort.signal.aborted) {
        try {
          await readEvents(`/api/sessions/${encodeURIComponent(this.id)}/stream`, this.token,
                           this.abort.signal, (name, data) => this.onEvent(name, data));
          if (this.ended || this.abort.signal.aborted) return;
          banner('The stream closed; reconnecting…', false);
        } catch (e) {
          if (this.abort.signal.aborted) return;
          if (e.status === 401 || e.status === 403) {
            banner('', false);
            this.askToken(e.message);
            return;
          }
          if (e.status && e.status < 500) {
            banner(`Cannot watch session ${this.id}: ${e.message}`, true);
            return;
          }
          banner(`The stream broke (${e.message}); reconnecting…`, true);
        }
        await new Promise((r) => setTimeout(r, delay));
        delay = Math.min(delay * 2, 5000);
      }
    }
    onEvent(name, data) {
      if (name === 'error') {
        stats.errors++;
        if (data.code === 'UNAUTHENTICATED' || data.code === 'PERMISSION_DENIED') {
          this.abort.abort();
          this.abort = new AbortController();
          this.askToken(data.message);
        } else {
          banner(`The server ended the stream: ${data.message}`, true);
        }
        return;
      }
      if (name === 'end') {
        this.ended = true;
        this.endMessage = data.end.message || '';
        const reason = (data.end.reason || '').replace('REASON_', '').toLowerCase().replace(/_/g, ' ');
        banner(`The session has ended (${world.status.replace('EPISODE_STATUS_', '')} at tick ${world.tick}): ${reason}${this.endMessage ? '. ' + this.endMessage : ''}`, false);
        setStatus(world.status, true);
        getJson(`/api/sessions/${encodeURIComponent(this.id)}`).then((info) => {
          this.info = info;
          this.describe();
        }).catch(() => {});
        dirty = true;
        return;
      }
      if (name === 'keyframe' || name === 'tick') banner('', false);
      handleEvent(name, data, {keepTrails: true});
      if (name !== 'meter') setStatus(world.status, this.ended);
    }
    stop() { this.abort.abort(); }
  }

  // A recording: seek, play, pause, step and speed over chunks of events.
  class ReplayView {
    constructor(name) {
      this.name = name;
      this.kind = 'recording';
      this.queue = [];
      this.head = 0;
      this.playing = false;
      this.speed = 10;
      this.atEnd = false;
      this.next = null;
      this.loading = null;
      this.abort = new AbortController();
      this.seekInfo = null;
      this.due = 0;
      this.lastFrame = 0;
      this.endMessage = '';
    }
    async start() {
      $('view-title').textContent = `Recording ${this.name}`;
      $('player').hidden = false;
      try {
        this.summary = await getJson(`/api/recordings/${encodeURIComponent(this.name)}`);
      } catch (e) {
        banner(`Cannot open recording ${this.name}: ${e.message}`, true);
        return;
      }
      const s = this.summary;
      this.first = num(s.firstTick);
      this.end = num(s.endTick);
      $('view-title').textContent = `Recording ${this.name} of session ${s.sessionId}` +
        (s.config && s.config.name ? ` — ${s.config.name}` : '');
      $('tick-limit').textContent = ` / ${this.end}`;
      setStatus(s.complete ? 'complete' : 'incomplete', false);
      const seek = $('seek');
      seek.min = String(this.first);
      seek.max = String(this.end);
      $('seek-tick').min = String(this.first);
      $('seek-tick').max = String(this.end);
      seek.oninput = () => { $('seek-tick').value = seek.value; };
      seek.onchange = () => this.seek(Number(seek.value));
      $('seek-go').onclick = () => this.seek(Number($('seek-tick').value));
      $('seek-tick').onkeydown = (e) => { if (e.key === 'Enter') this.seek(Number($('seek-tick').value)); };
      $('play').onclick = () => this.toggle();
      $('step').onclick = () => this.step();
      $('speed').onchange = () => { this.speed = Number($('speed').value); };
      this.speed = Number($('speed').value);
      await this.seek(this.first);
    }
    buffered() { return this.queue.length - this.head; }
    lastQueuedTick() {
      for (let i = this.queue.length - 1; i >= this.head; i--) {
        if (this.queue[i].name === 'tick') return num(this.queue[i].data.tick.tick);
      }
      return world.tick - 1;
    }
    // Shows S_target: the newest keyframe at or before it, then its ticks.
    async seek(target) {
      target = Math.max(this.first, Math.min(this.end, Math.floor(target) || 0));
      this.abort.abort();
      this.abort = new AbortController();
      this.queue = [];
      this.head = 0;
      this.atEnd = false;
      this.next = null;
      world.clear();
      meter.clear();
      charts.clear();
      trace.clear();
      let keyframe = null;
      const signal = this.abort.signal;
      const load = readEvents(
        `/api/recordings/${encodeURIComponent(this.name)}/stream?from=${target}&count=${CHUNK}`,
        '', signal, (name, data) => {
          if (name === 'keyframe' && keyframe === null) {
            keyframe = num(data.keyframe.tick);
            handleEvent(name, data);
          } else if (name === 'trace') {
            // The ticks before the keyframe, for the trace strip.
            handleEvent(name, data);
          } else if (name === 'chunk') {
            this.next = num(data.next);
          } else if (name === 'end') {
            this.atEnd = true;
            this.endMessage = data.end.message || '';
          } else if (this.queue.length === this.head &&
                     ((name === 'tick' && num(data.tick.tick) < target) ||
                      (name === 'meter' && num(data.tick) <= target) ||
                      (name === 'keyframe' && num(data.keyframe.tick) <= target))) {
            handleEvent(name, data, {keepTrails: true});
          } else {
            this.queue.push({name, data});
          }
        });
      this.loading = load;
      try {
        await load;
      } catch (e) {
        if (signal.aborted) return;
        banner(`Cannot seek to tick ${target}: ${e.message}`, true);
        return;
      } finally {
        if (this.loading === load) this.loading = null;
      }
      this.seekInfo = {target, keyframe, tick: world.tick};
      banner(this.atEnd && this.buffered() === 0 && world.tick >= this.end ? this.endBanner() : '', false);
      $('seek').value = String(world.tick);
      $('seek-tick').value = String(world.tick);
      dirty = true;
    }
    endBanner() { return `End of the recording: ${this.endMessage}`; }
    // More events after the buffered ones.
    fetchMore() {
      if (this.loading || this.atEnd || this.next === null) return;
      const from = this.next;
      const signal = this.abort.signal;
      this.next = null;
      const load = readEvents(
        `/api/recordings/${encodeURIComponent(this.name)}/stream?next=${from}&count=${CHUNK}`,
        '', signal, (name, data) => {
          if (name === 'chunk') this.next = num(data.next);
          else if (name === 'end') { this.atEnd = true; this.endMessage = data.end.message || ''; }
          else this.queue.push({name, data});
        });
      this.loading = load;
      load.catch((e) => { if (!signal.aborted) banner(`Cannot read the recording: ${e.message}`, true); })
        .finally(() => { if (this.loading === load) this.loading = null; });
    }
    // Applies one tick (and the events that belong with it); false when
    // none is buffered.
    stepOne() {
      let applied = false;
      while (this.head < this.queue.length) {
        const ev = this.queue[this.head];
        if (ev.name === 'tick') {
          if (applied) break;
          applied = true;
        }
        this.head++;
        handleEvent(ev.name, ev.data, {keepTrails: true});
      }
      if (this.head > 4096) {
        this.queue = this.queue.slice(this.head);
        this.head = 0;
      }
      return applied;
    }
    step() {
      this.pause();
      if (!this.stepOne()) {
        this.fetchMore();
        if (this.loading) this.loading.then(() => this.stepOne());
      }
      this.afterMove();
    }
    afterMove() {
      $('seek').value = String(world.tick);
      $('seek-tick').value = String(world.tick);
      if (this.buffered() < Math.max(200, this.speed * 3)) this.fetchMore();
      if (this.atEnd && this.buffered() === 0) {
        this.pause();
        banner(this.endBanner(), false);
      }
      dirty = true;
    }
    toggle() { if (this.playing) this.pause(); else this.play(); }
    play() {
      if (this.atEnd && this.buffered() === 0) return;
      this.playing = true;
      this.due = 0;
      this.lastFrame = performance.now();
      $('play').textContent = 'Pause';
    }
    pause() {
      this.playing = false;
      $('play').textContent = 'Play';
    }
    onFrame(now) {
      if (!this.playing) return;
      this.due += (now - this.lastFrame) * this.speed / 1000;
      this.lastFrame = now;
      let moved = false;
      while (this.due >= 1) {
        if (!this.stepOne()) { this.due = 0; break; }
        this.due -= 1;
        moved = true;
      }
      if (moved || this.buffered() === 0) this.afterMove();
    }
    onTable() { $('position').textContent = `tick ${world.tick} of ${this.first}–${this.end}`; }
    stop() { this.abort.abort(); this.pause(); }
  }

  // ---- the list of sessions and recordings -------------------------------
  let listTimer = null;
  async function refreshList() {
    if (gateway.server !== null) {
      try {
        const list = await getJson('/api/sessions');
        const tbody = $('sessions').tBodies[0];
        tbody.textContent = '';
        for (const s of (list.sessions || []).slice().reverse()) {
          const tr = tbody.insertRow();
          const a = document.createElement('a');
          a.href = `#/session/${encodeURIComponent(s.sessionId)}`;
          a.textContent = s.sessionId;
          tr.insertCell().appendChild(a);
          tr.insertCell().textContent = (s.config && s.config.name) || '';
          tr.insertCell().textContent = (s.status || '').replace('EPISODE_STATUS_', '');
          tr.insertCell().textContent = `${num(s.tick)} / ${num(s.config && s.config.tickLimit)}`;
          tr.insertCell().textContent = String((s.agents || []).length);
          tr.insertCell().textContent = (s.agents || []).map((g) => num(g.score && g.score.food)).join(' · ');
          tr.insertCell().textContent = String(num(s.watchers));
          tr.insertCell().textContent = s.config && s.config.watchAccess === 'WATCH_ACCESS_TOKEN' ? 'watch token' : 'public';
        }
        $('sessions-note').textContent = (list.sessions || []).length ? '' : 'No sessions yet.';
        $('sessions-note').className = 'note';
      } catch (e) {
        $('sessions-note').textContent = e.message;
        $('sessions-note').className = 'note error';
      }
    } else {
      $('sessions-note').textContent = 'This gateway serves recordings only.';
    }
    if (gateway.recordings !== null) {
      try {
        const list = await getJson('/api/recordings');
        const tbody = $('recordings').tBodies[0];
        tbody.textContent = '';
        for (const r of (list.recordings || []).slice().reverse()) {
          const tr = tbody.insertRow();
          const a = document.createElement('a');
          a.href = `#/recording/${encodeURIComponent(r.name)}`;
          a.textContent = r.name;
          tr.insertCell().appendChild(a);
          tr.insertCell().textContent = r.sessionId || r.error || '';
          tr.insertCell().textContent = (r.config && r.config.name) || '';
          tr.insertCell().textContent = `${(num(r.sizeBytes) / 1024).toFixed(1)} KiB`;
          tr.insertCell().textContent = new Date(num(r.modifiedUnixS) * 1000).toLocaleString();
        }
        $('recordings-note').textContent = (list.recordings || []).length ? '' : 'No recordings.';
        $('recordings-note').className = 'note';
      } catch (e) {
        $('recordings-note').textContent = e.message;
        $('recordings-note').className = 'note error';
      }
    } else {
      $('recordings-note').textContent = 'This gateway has no recordings.';
    }
  }

  function route() {
    if (current) current.stop();
    current = null;
    clearInterval(listTimer);
    banner('', false);
    $('token-form').hidden = true;
    $('player').hidden = true;
    world.clear();
    meter.clear();
    charts.clear();
    trace.clear();
    selectedAgent = null;
    $('trace-panel').hidden = true;
    $('agents').tBodies[0].textContent = '';
    $('tick').textContent = '0';
    const hash = location.hash.replace(/^#/, '');
    let m;
    if ((m = /^\/session\/([^/]+)$/.exec(hash))) {
      $('list-view').hidden = true;
      $('view').hidden = false;
      current = new LiveView(decodeURIComponent(m[1]));
      current.start();
    } else if ((m = /^\/recording\/([^/]+)$/.exec(hash))) {
      $('list-view').hidden = true;
      $('view').hidden = false;
      current = new ReplayView(decodeURIComponent(m[1]));
      current.start();
    } else {
      $('view').hidden = true;
      $('list-view').hidden = false;
      refreshList();
      listTimer = setInterval(refreshList, 2000);
    }
  }

  document.addEventListener('keydown', (e) => {
    if (!(current instanceof ReplayView) || e.target.tagName === 'INPUT') return;
    if (e.key === ' ') { e.preventDefault(); current.toggle(); }
    if (e.key === 'ArrowRight') current.step();
  });
  window.addEventListener('hashchange', route);

  // ---- what the tests (tests/web/) read --------------------------------
  window.umwelt = {
    state() {
      const bodies = [...world.bodies.values()].map((b) => ({
        id: b.id, x: b.x, y: b.y, heading: b.heading, active: b.active,
        score: b.score, color: colorOf(b.id),
      }));
      const food = [...world.foodCells].sort((a, b) => a - b)
        .map((i) => [i % world.width, Math.floor(i / world.width)]);
      const trails = {};
      for (const [id, t] of world.trails) trails[id] = t.slice();
      return {
        view: current ? current.kind : 'list',
        synced: world.synced, sessionId: world.sessionId, tick: world.tick,
        status: world.status, width: world.width, height: world.height,
        mazeText: world.mazeText, food, bodies, trails,
        drawnTick: renderer.drawnTick, keyframeTick: world.keyframeTick,
        ended: !!(current && current.ended), endMessage: current ? current.endMessage : '',
        seek: current && current.seekInfo ? current.seekInfo : null,
        buffered: current && current.buffered ? current.buffered() : 0,
        negativeValence: Object.fromEntries(meter.negative),
        windows: meter.windows.size,
      };
    },
    geometry() { return {cell: renderer.cell, width: renderer.canvas.width, height: renderer.canvas.height}; },
    centre(x, y) { return renderer.centre(x, y); },
    pixel(x, y) {
      const [px, py] = renderer.centre(x, y);
      return [...renderer.ctx.getImageData(px, py, 1, 1).data];
    },
    colors: COLORS,
    colorOf,
    stats() {
      return Object.assign({fps: renderer.fps(), drawMs: renderer.drawMs, frames: renderer.count,
                            gaps: world.gaps, animationFrames: animationFrames.length}, stats);
    },
    drawNow,
    player() { return current instanceof ReplayView ? current : null; },
    // The strip as last drawn: its agent, ticks, the columns with an
    // enaction, those annotated, the brackets drawn.
    trace() { return Object.assign({}, strip.shown); },
    selectAgent,
    // How many pixels of the glyph in the strip's column `i` (0: the
    // oldest) are not its white ground.
    stripGlyphInk(i) {
      const d = strip.ctx.getImageData(4 + i * COL, GLYPH_Y - 8, COL, 16).data;
      let n = 0;
      for (let i = 0; i < d.length; i += 4) if (d[i] < 250 || d[i + 1] < 250 || d[i + 2] < 250) n++;
      return n;
    },
  };

  getJson('/api/info').then((info) => {
    gateway = info;
    const parts = [];
    if (info.server) parts.push(`server ${info.server}` + (info.serverInfo && info.serverInfo.serverVersion ? ` (umwelt ${info.serverInfo.serverVersion})` : info.serverInfo && info.serverInfo.message ? ` — ${info.serverInfo.message}` : ''));
    if (info.recordingsDir) parts.push(`recordings in ${info.recordingsDir}`);
    $('gateway').textContent = parts.join(' · ');
  }).catch((e) => {
    $('gateway').textContent = `the gateway does not answer: ${e.message}`;
  }).finally(route);
})();
