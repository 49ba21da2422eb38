// The gateway's requests and streams without a browser (Node's fetch and
// raw HTTP), and a protected session watched in a real headless Chromium.
'use strict';
const test = require('node:test');
const assert = require('node:assert/strict');
const fs = require('node:fs');
const http = require('node:http');
const net = require('node:net');
const path = require('node:path');
const s = require('./support');

test.after(s.stopAll);

let env = null;
// One server, one gateway, one recorded session for the tests below.
async function setUp() {
  if (env) return env;
  const dir = s.tempDir('gateway');
  const recordDir = path.join(dir, 'recordings');
  fs.mkdirSync(recordDir);
  const server = await s.startServer(recordDir);
  const id = s.umwelt(['--server', server.address, 'session', 'create', '--ticks', '40']).split('\n')[0].trim();
  const agent = s.startAgent('umwelt-el', ['--server', server.address, '--session', id]);
  await new Promise((r) => agent.on('exit', r));
  const gateway = await s.startGateway(['--server', server.address, 'web']);
  const offline = await s.startGateway(['web', '--recordings', recordDir]);
  env = {dir, recordDir, server, id, gateway, offline, rpc: s.grpcClient(server.address)};
  return env;
}

async function get(url, headers = {}) {
  const res = await fetch(url, {headers});
  const text = await res.text();
  let body = null;
  try { body = JSON.parse(text); } catch (_) { /* not JSON */ }
  return {status: res.status, body, text, type: res.headers.get('content-type')};
}

// On one keep-alive connection: a POST whose body comes after its
// headers, then a GET; the two status codes.
function postThenGet(url) {
  const u = new URL(url);
  return new Promise((resolve, reject) => {
    const socket = net.connect(Number(u.port), u.hostname);
    let text = '';
    socket.on('error', reject);
    let asked = false;
    socket.on('data', (d) => {
      text += d;
      const codes = [...text.matchAll(/HTTP\/1\.1 (\d{3}) /g)].map((m) => m[1]);
      if (codes.length === 1 && !asked && /\}$/.test(text)) {
        asked = true;  // the 405 and its body, whole: then the GET
        socket.write(`GET /api/info HTTP/1.1\r\nHost: ${u.host}\r\n\r\n`);
      } else if (codes.length === 2) {
        socket.destroy();
        resolve(codes);
      }
    });
    socket.write(`POST /api/sessions HTTP/1.1\r\nHost: ${u.host}\r\nContent-Length: 2\r\n\r\n`);
    setTimeout(() => socket.write('{}'), 50);
    setTimeout(() => { socket.destroy(); resolve([text.slice(0, 200)]); }, 5000);
  });
}

// A raw request with any Host header (fetch sets its own).
function rawGet(url, host) {
  return new Promise((resolve, reject) => {
    const u = new URL(url);
    const req = http.request({host: u.hostname, port: u.port, path: u.pathname, method: 'GET',
                              headers: {Host: host}}, (res) => {
      let body = '';
      res.on('data', (d) => { body += d; });
      res.on('end', () => resolve({status: res.statusCode, body: JSON.parse(body)}));
    });
    req.on('error', reject);
    req.end();
  });
}

// A uint64 of protobuf's JSON mapping (a string; absent when 0).
const n = (v) => Number(v || 0);

// The events of an SSE response, parsed.
function parseEvents(text) {
  return text.split('\n\n').filter((b) => b.startsWith('event: ')).map((b) => {
    const [ev, data] = b.split('\n');
    return {name: ev.slice(7), data: JSON.parse(data.slice(6))};
  });
}

test('bad requests get a 4xx naming what is wrong, and nothing else changes', {timeout: 60000}, async () => {
  const {gateway, offline, id} = await setUp();
  const g = gateway.url;
  const rec = `${id}.umwrec`;
  const cases = [
    [`${g}/nothing-here`, 404, /no such page: \/nothing-here/],
    [`${g}/api/nope`, 404, /no such API path/],
    [`${g}/api/sessions/s-none`, 404, /s-none/],
    [`${g}/api/sessions/bad%20id!`, 400, /a session id is/],
    [`${g}/api/sessions?x=1`, 400, /unknown query parameter 'x'/],
    [`${g}/api/recordings/..%2F..%2Fetc%2Fpasswd`, 404, /./],
    [`${offline.url}/api/recordings/..passwd.umwrec`, 400, /./],
    [`${offline.url}/api/recordings/nope.umwrec`, 404, /no recording nope.umwrec/],
    [`${offline.url}/api/recordings/${rec}/stream`, 400, /give one of 'from'/],
    [`${offline.url}/api/recordings/${rec}/stream?from=x`, 400, /'from' must be a whole number/],
    [`${offline.url}/api/recordings/${rec}/stream?from=-1`, 400, /'from' must be a whole number/],
    [`${offline.url}/api/recordings/${rec}/stream?from=1&next=2`, 400, /give one of/],
    [`${offline.url}/api/recordings/${rec}/stream?from=1&bogus=2`, 400, /unknown query parameter 'bogus' \(expected from, next, count\)/],
    [`${offline.url}/api/recordings/${rec}/stream?from=1&count=0`, 400, /'count' must be 1 to 10000/],
    [`${offline.url}/api/recordings/${rec}/stream?from=999`, 416, /past the end of the recording \(tick 40\)/],
    [`${offline.url}/api/sessions`, 409, /recordings only/],
  ];
  for (const [url, status, message] of cases) {
    const r = await get(url);
    assert.equal(r.status, status, `${url}: ${r.text}`);
    assert.ok(r.body && r.body.code && message.test(r.body.message), `${url}: ${r.text}`);
  }
  // Traversal in the raw path, below what fetch normalises.
  const raw = await new Promise((resolve) => {
    const u = new URL(g);
    http.get({host: u.hostname, port: u.port, path: '/../../etc/passwd'}, (res) => {
      res.resume();
      res.on('end', () => resolve(res.statusCode));
    });
  });
  assert.ok(raw === 404 || raw === 400, `raw traversal: ${raw}`);
  const post = await fetch(`${g}/api/sessions`, {method: 'POST', body: '{}'});
  assert.equal(post.status, 405);
  // A refused request's body, sent after its headers, is read and dropped:
  // the next request on the same connection is answered as itself.
  assert.deepEqual(await postThenGet(g), ['405', '200']);
  // Another site's name for 127.0.0.1 (DNS rebinding): refused.
  const rebound = await rawGet(`${g}/api/info`, 'evil.example:80');
  assert.equal(rebound.status, 403);
  assert.match(rebound.body.message, /not this gateway's address/);
  // Still serving, and the assets are the embedded ones.
  assert.equal((await get(`${g}/api/info`)).status, 200);
  const page = await get(`${g}/`);
  assert.equal(page.status, 200);
  assert.match(page.type, /text\/html/);
  assert.match((await get(`${g}/uPlot.iife.min.js`)).text, /uPlot/);
  const list = await get(`${offline.url}/api/recordings`);
  assert.deepEqual(list.body.recordings.map((r) => r.name), [rec]);
});

test('umwelt web refuses an address off loopback without --insecure-listen', () => {
  const {spawnSync} = require('node:child_process');
  const r = spawnSync(path.join(s.bin, 'umwelt'), ['web', '--recordings', '.', '--listen', '0.0.0.0:0'],
                      {encoding: 'utf8', timeout: 10000});
  assert.equal(r.status, 2);
  assert.match(r.stderr, /not a loopback address.*--insecure-listen/);
  const bad = spawnSync(path.join(s.bin, 'umwelt'), ['web', '--recordings', '.', '--listen', 'nonsense'],
                        {encoding: 'utf8', timeout: 10000});
  assert.equal(bad.status, 2);
  assert.match(bad.stderr, /expected HOST:PORT/);
});

test('a recording chunk is a keyframe, a meter, a trace, its ticks and meters, then the next tick', {timeout: 60000}, async () => {
  const {offline, id} = await setUp();
  const r = await get(`${offline.url}/api/recordings/${id}.umwrec/stream?from=12&count=5`);
  assert.equal(r.status, 200);
  assert.match(r.type, /text\/event-stream/);
  const events = parseEvents(r.text);
  assert.equal(events[0].name, 'keyframe');
  assert.equal(n(events[0].data.keyframe.tick), 0);  // the default keyframe interval is 100
  assert.equal(events[1].name, 'meter');
  // The trace strip's ticks before the keyframe: none before tick 0.
  assert.deepEqual(events[2], {name: 'trace', data: {ticks: []}});
  const ticks = events.filter((e) => e.name === 'tick').map((e) => n(e.data.tick.tick));
  assert.deepEqual(ticks, Array.from({length: 17}, (_, i) => i));
  assert.deepEqual(events.at(-1), {name: 'chunk', data: {next: '17'}});
  const more = parseEvents((await get(`${offline.url}/api/recordings/${id}.umwrec/stream?next=17&count=100`)).text);
  assert.equal(more[0].name, 'tick');
  assert.equal(more[0].data.tick.tick, '17');
  assert.equal(more.at(-1).name, 'end');
  assert.match(more.at(-1).data.end.message, /ends at tick 40 \(complete/);
});

// A sanitised server and agent play about 150 lockstep ticks a second here:
// the 40000 ticks would take minutes, so that build leaves this test to the
// release one.
const sanitized = process.env.UMWELT_SANITIZED === '1';
test('a viewer that stops reading gets keyframes, not a growing queue', {
  timeout: 200000,
  skip: sanitized && 'a sanitised build plays the 40000 ticks too slowly; the release build runs it',
}, async () => {
  const {server, rpc} = await setUp();
  // A gateway whose sockets hold little (16 KB sent; the kernel's own
  // grows to 4 MB here, which held from 7000 to over 40000 ticks' events
  // from run to run), and a fast lockstep session with far more ticks than
  // that and the gateway's queue for one viewer (1024 events) hold.
  const gateway = await s.startGateway(['--server', server.address, 'web', '--send-buffer-kb', '16']);
  const TICKS = 20000;
  const id = s.umwelt(['--server', server.address, 'session', 'create', '--ticks', String(TICKS)])
      .split('\n')[0].trim();
  const u = new URL(gateway.url);
  const events = [];
  let reading = false;
  let res = null;
  const done = new Promise((resolve, reject) => {
    const req = http.get({host: u.hostname, port: u.port, path: `/api/sessions/${id}/stream`}, (r) => {
      res = r;
      assert.equal(res.statusCode, 200);
      res.setEncoding('utf8');
      res.pause();
      let buf = '';
      res.on('data', (d) => {
        buf += d;
        let i;
        while ((i = buf.indexOf('\n\n')) >= 0) {
          const block = buf.slice(0, i);
          buf = buf.slice(i + 2);
          if (!block.startsWith('event: ')) continue;
          const [ev, data] = block.split('\n');
          events.push({name: ev.slice(7), data: JSON.parse(data.slice(6))});
          if (ev === 'event: end') { req.destroy(); resolve(); }
        }
      });
      res.on('end', resolve);
    });
    req.on('error', (e) => (reading ? resolve() : reject(e)));
  });
  await s.waitFor('the stream to open', () => res !== null);
  s.startAgent('umwelt-el', ['--server', server.address, '--session', id]);
  // The viewer reads nothing until the whole session has been played, however
  // fast or slow this machine plays it.
  await s.waitFor('the session to end', async () => n((await rpc.getSession(id)).tick) === TICKS,
      180000);
  reading = true;
  res.resume();
  await done;
  const keyframes = events.filter((e) => e.name === 'keyframe').map((e) => n(e.data.keyframe.tick));
  // A resync is a keyframe that skips ticks (the viewer's queue was
  // dropped); the session's own keyframes come every 100 ticks, each right
  // after the tick before it.
  let expected = null;
  let resyncs = 0;
  for (const e of events) {
    if (e.name === 'keyframe') {
      const t = n(e.data.keyframe.tick);
      if (expected !== null && t > expected) resyncs++;
      expected = t;
    }
    if (e.name === 'tick') expected = n(e.data.tick.tick) + 1;
  }
  assert.ok(resyncs >= 1, `keyframes at ${keyframes.slice(0, 20)}`);
  // After every keyframe the ticks go on from its tick, without a gap.
  let next = null;
  for (const e of events) {
    if (e.name === 'keyframe') next = n(e.data.keyframe.tick);
    if (e.name === 'tick') {
      assert.equal(n(e.data.tick.tick), next, 'ticks follow their keyframe');
      next++;
    }
  }
  assert.equal(events.at(-1).name, 'end');
  assert.equal(next, TICKS);
});

test('a protected session: the page asks for the token, which stays out of URLs and logs', {timeout: 90000}, async () => {
  const {dir, server, gateway} = await setUp();
  const tokenFile = path.join(dir, 'watch.token');
  const id = s.umwelt(['--server', server.address, 'session', 'create', '--ticks', '400',
                       '--clock', 'realtime', '--period-ms', '25', '--watch-token-out', tokenFile])
      .split('\n')[0].trim();
  const token = fs.readFileSync(tokenFile, 'utf8').trim();
  s.startAgent('umwelt-el', ['--server', server.address, '--session', id]);
  // Without the token, and with a wrong one.
  const none = await get(`${gateway.url}/api/sessions/${id}/stream`);
  assert.equal(none.status, 401);
  assert.match(none.body.message, /watch token/);
  const wrong = await get(`${gateway.url}/api/sessions/${id}/stream`, {Authorization: 'Bearer 0123'});
  assert.equal(wrong.status, 403);
  const context = await s.launchBrowser();
  let page = null;
  await s.keepScreenshotsOnFailure('protected', () => (page ? [page] : []), async () => {
    page = await s.openPage(context, `${gateway.url}/#/session/${id}`);
    await page.waitForSelector('#token-form:not([hidden])');
    await page.fill('#token', 'not-the-token');
    await page.click('#token-submit');
    await s.waitFor('the refusal', async () => /watch token/i.test(await page.textContent('#token-error')));
    assert.ok(await page.isVisible('#token-form'));
    await page.fill('#token', token);
    await page.click('#token-submit');
    await s.waitFor('ticks of the protected session',
        async () => Number(await page.textContent('#tick')) > 20, 30000);
    assert.ok(!(await page.isVisible('#token-form')));
    // Several browsers with the token share the one stream.
    const second = await s.openPage(context, `${gateway.url}/#/session/${id}`);
    await second.waitForSelector('#token-form:not([hidden])');
    await second.fill('#token', token);
    await second.click('#token-submit');
    await s.waitFor('the second page', async () => Number(await second.textContent('#tick')) > 0);
    const info = await env.rpc.getSession(id);
    if (info.status === 'EPISODE_STATUS_RUNNING') assert.equal(info.watchers, 1);
    for (const p of [page, second]) {
      for (const url of p.urls) assert.ok(!url.includes(token), `the token is in a URL: ${url}`);
      // The refused attempt shows as a failed fetch; nothing else.
      assert.deepEqual(p.consoleErrors.filter((e) => !/status of 40[13]/.test(e)), []);
    }
  });
  assert.ok(!gateway.child.output.includes(token), 'the token is in the gateway\'s output');
});
