// What the browser tests of `umwelt web` share: real processes (an
// umwelt-server, agents, gateways) started on 127.0.0.1:0 and stopped by
// their pid when the test ends, Debian's chromium driven by playwright-core,
// a gRPC client of the server (to check the page against the server's own
// answers), and the state S_T rebuilt from a tick stream.
'use strict';
const {spawn, execFileSync} = require('node:child_process');
const fs = require('node:fs');
const os = require('node:os');
const path = require('node:path');
const readline = require('node:readline');
const grpc = require('@grpc/grpc-js');
const protoLoader = require('@grpc/proto-loader');
const {chromium} = require('playwright-core');

const bin = process.env.UMWELT_BIN_DIR || path.resolve(__dirname, '../../build/bin');
const protoDir = path.resolve(__dirname, '../../proto');
const artifacts = process.env.UMWELT_WEB_ARTIFACTS ||
    path.resolve(__dirname, '../../build/tests/web/artifacts');
const chromiumPath = process.env.UMWELT_CHROMIUM || '/usr/bin/chromium';

const children = [];
const cleanups = [];
const dirs = [];

// A temporary directory, removed by stopAll.
function tempDir(name) {
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), `umwelt-web-${name}-`));
  dirs.push(dir);
  return dir;
}

// Starts `program args…`, resolves with the child and its first stdout line
// matching `pattern` (within `ms`). Its output is kept in child.output.
function start(program, args, pattern, ms = 20000) {
  const child = spawn(program, args, {stdio: ['ignore', 'pipe', 'pipe']});
  children.push(child);
  child.output = '';
  child.stderr.on('data', (d) => { child.output += d; });
  const lines = readline.createInterface({input: child.stdout});
  return new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(
        `${path.basename(program)} printed no ${pattern} within ${ms} ms:\n${child.output}`)), ms);
    let found = false;
    lines.on('line', (line) => {
      child.output += line + '\n';
      const m = pattern.exec(line);
      if (m && !found) {
        found = true;
        clearTimeout(timer);
        resolve({child, match: m});
      }
    });
    child.on('exit', (code) => {
      if (!found) {
        clearTimeout(timer);
        reject(new Error(`${path.basename(program)} exited ${code}:\n${child.output}`));
      }
    });
  });
}

// Servers and gateways end with this process, however it ends
// (--parent-pid).
async function startServer(recordDir, extra = []) {
  const {child, match} = await start(path.join(bin, 'umwelt-server'),
      ['--listen', '127.0.0.1:0', '--log-level', 'warn', '--parent-pid', String(process.pid)]
          .concat(recordDir ? ['--record-dir', recordDir] : ['--no-record'], extra),
      /^listening on (\S+)/);
  return {child, address: match[1]};
}

async function startGateway(args) {
  const {child, match} = await start(path.join(bin, 'umwelt'),
      args.concat(['--listen', '127.0.0.1:0', '--parent-pid', String(process.pid)])
          .filter((a) => a !== null),
      /^serving (http:\/\/\S+)/);
  return {child, url: match[1]};
}

// `umwelt ARGS…`: its stdout.
function umwelt(args) {
  return execFileSync(path.join(bin, 'umwelt'), args, {encoding: 'utf8', timeout: 20000});
}

function startAgent(program, args) {
  const child = spawn(path.join(bin, program), args, {stdio: ['ignore', 'ignore', 'pipe']});
  children.push(child);
  child.output = '';
  child.stderr.on('data', (d) => { child.output += d; });
  return child;
}

async function launchBrowser() {
  const profile = fs.mkdtempSync(path.join(os.tmpdir(), 'umwelt-web-chromium-'));
  const context = await chromium.launchPersistentContext(profile, {
    executablePath: chromiumPath,
    headless: true,
    viewport: {width: 1280, height: 900},
    deviceScaleFactor: 1,
    // The closed network refuses Chromium's own connections: none are made.
    args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
           '--disable-background-networking', '--disable-component-update',
           '--disable-sync', '--disable-dev-shm-usage'],
  });
  cleanups.push(async () => {
    await context.close().catch(() => {});
    fs.rmSync(profile, {recursive: true, force: true});
  });
  return context;
}

// A page that records its console errors, failed requests and every URL
// it asked for.
async function openPage(context, url) {
  const page = await context.newPage();
  page.consoleErrors = [];
  page.urls = [];
  page.on('console', (m) => { if (m.type() === 'error') page.consoleErrors.push(m.text()); });
  page.on('pageerror', (e) => page.consoleErrors.push(String(e)));
  page.on('request', (r) => page.urls.push(r.url()));
  await page.goto(url);
  return page;
}

async function screenshot(page, name) {
  fs.mkdirSync(artifacts, {recursive: true});
  const file = path.join(artifacts, name);
  await page.screenshot({path: file});
  return file;
}

// Runs `body`; on failure keeps a screenshot of every page in `pages()`.
async function keepScreenshotsOnFailure(name, pages, body) {
  try {
    await body();
  } catch (e) {
    let i = 0;
    for (const p of pages()) {
      try {
        const f = await screenshot(p, `${name}-failure-${i++}.png`);
        console.error(`screenshot kept: ${f}`);
      } catch (_) { /* the page is gone */ }
    }
    throw e;
  }
}

async function stopAll() {
  for (const c of cleanups.splice(0).reverse()) await c();
  for (const child of children.splice(0)) {
    if (child.exitCode === null && child.signalCode === null) {
      child.kill('SIGTERM');
      await new Promise((r) => {
        const t = setTimeout(() => { child.kill('SIGKILL'); r(); }, 5000);
        child.on('exit', () => { clearTimeout(t); r(); });
      });
    }
  }
  for (const dir of dirs.splice(0)) fs.rmSync(dir, {recursive: true, force: true});
}

// ---- the server over gRPC ------------------------------------------------
function grpcClient(address) {
  const def = protoLoader.loadSync(['umwelt/v1/umwelt.proto', 'umwelt/v1/recording.proto'], {
    includeDirs: [protoDir], longs: String, enums: String, defaults: true, oneofs: true,
  });
  const v1 = grpc.loadPackageDefinition(def).umwelt.v1;
  const creds = grpc.credentials.createInsecure();
  const sessions = new v1.SessionService(address, creds);
  const agents = new v1.AgentService(address, creds);
  cleanups.push(async () => { sessions.close(); agents.close(); });
  const deadline = () => new Date(Date.now() + 10000);
  return {
    getSession: (id) => new Promise((resolve, reject) => sessions.GetSession(
        {sessionId: id}, {deadline: deadline()}, (e, r) => (e ? reject(e) : resolve(r.session)))),
    // Every message of StreamTicks from tick 0 until `until(messages)` or
    // the end of the stream.
    streamTicks: (id, until, token) => new Promise((resolve, reject) => {
      const md = new grpc.Metadata();
      if (token) md.add('authorization', `Bearer ${token}`);
      const call = sessions.StreamTicks({sessionId: id, fromTick: 0}, md,
                                        {deadline: new Date(Date.now() + 60000)});
      const messages = [];
      let done = false;
      call.on('data', (m) => {
        messages.push(m);
        if (!done && until && until(messages)) { done = true; call.cancel(); resolve(messages); }
      });
      call.on('error', (e) => { if (!done) { done = true; e.code === grpc.status.CANCELLED ? resolve(messages) : reject(e); } });
      call.on('end', () => { if (!done) { done = true; resolve(messages); } });
    }),
    join: (id) => new Promise((resolve, reject) => agents.Join(
        {sessionId: id, name: 'web test'}, {deadline: deadline()}, (e, r) => (e ? reject(e) : resolve(r)))),
    experimentStream: () => agents.ExperimentStream(),
  };
}

// S_T from StreamTicks messages (a keyframe, then ticks), as the page
// should show it: {tick, bodies: {id: {x, y, heading, active}}, food: Set}.
function stateAt(messages, target) {
  let s = null;
  for (const m of messages) {
    if (m.keyframe) {
      const k = m.keyframe;
      if (Number(k.tick) > target) break;
      s = {tick: Number(k.tick), mazeText: k.mazeText, width: k.width, height: k.height,
           food: new Set(k.food.map((p) => `${p.x},${p.y}`)), bodies: {}};
      for (const b of k.bodies) {
        s.bodies[b.agentId] = {x: b.position.x, y: b.position.y, heading: b.heading,
                               active: b.active, score: b.score};
      }
    } else if (m.tick && s) {
      const t = m.tick;
      if (Number(t.tick) < s.tick) continue;
      if (Number(t.tick) >= target) break;
      const seen = new Set();
      for (const e of t.events) {
        s.bodies[e.agentId] = Object.assign(s.bodies[e.agentId] || {}, {
          x: e.position.x, y: e.position.y, heading: e.heading, active: true});
        seen.add(e.agentId);
      }
      for (const id of Object.keys(s.bodies)) if (!seen.has(id)) s.bodies[id].active = false;
      for (const p of t.foodEaten) s.food.delete(`${p.x},${p.y}`);
      for (const p of t.foodAdded) s.food.add(`${p.x},${p.y}`);
      for (const sc of t.scores) if (s.bodies[sc.agentId]) s.bodies[sc.agentId].score = sc;
      s.tick = Number(t.tick) + 1;
    }
  }
  return s;
}

// The walls of a maze text, as a Set of "x,y".
function walls(mazeText) {
  const rows = mazeText.split('\n').filter((r) => r.length && r[0] !== ';');
  const out = new Set();
  rows.forEach((row, y) => { for (let x = 0; x < row.length; x++) if (row[x] === '#') out.add(`${x},${y}`); });
  return out;
}

// Fails with `what` unless `check()` (awaited) holds within `ms`.
async function waitFor(what, check, ms = 20000) {
  const end = Date.now() + ms;
  for (;;) {
    const v = await check();
    if (v) return v;
    if (Date.now() > end) throw new Error(`timed out waiting for ${what}`);
    await new Promise((r) => setTimeout(r, 100));
  }
}

module.exports = {
  artifacts, bin, grpcClient, keepScreenshotsOnFailure, launchBrowser, openPage,
  screenshot, start, startAgent, startGateway, startServer, stateAt, stopAll,
  tempDir, umwelt, waitFor, walls,
};
