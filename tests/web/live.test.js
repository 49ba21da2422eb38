// The live view and the replay of its recording, in a real headless
// Chromium: a server, a two-agent session (an EL and an RL agent), the
// gateway, and the page checked against the server's own answers.
'use strict';
const test = require('node:test');
const assert = require('node:assert/strict');
const fs = require('node:fs');
const path = require('node:path');
const s = require('./support');

const KEYFRAMES = 25;
const TICKS = 160;

test.after(s.stopAll);

// What the page shows of S_T, against S_T rebuilt from StreamTicks.
function checkState(shown, expected, where) {
  assert.equal(shown.tick, expected.tick, `${where}: tick`);
  assert.equal(shown.width, expected.width, `${where}: width`);
  assert.equal(shown.height, expected.height, `${where}: height`);
  assert.deepEqual(new Set(shown.food.map(([x, y]) => `${x},${y}`)), expected.food, `${where}: food`);
  for (const b of shown.bodies) {
    const e = expected.bodies[b.id];
    assert.ok(e, `${where}: ${b.id} is not in the stream`);
    assert.deepEqual({x: b.x, y: b.y, heading: b.heading, active: b.active},
                     {x: e.x, y: e.y, heading: e.heading, active: e.active}, `${where}: ${b.id}`);
  }
  assert.equal(shown.bodies.length, Object.keys(expected.bodies).length, `${where}: bodies`);
}

// The pixel at the centre of every cell is the colour of what is there.
function checkPixels(shown, pixels, colors, where) {
  const wallSet = s.walls(shown.mazeText);
  const food = new Set(shown.food.map(([x, y]) => `${x},${y}`));
  const bodies = new Map(shown.bodies.filter((b) => b.active).map((b) => [`${b.x},${b.y}`, b]));
  const trails = new Set();
  for (const t of Object.values(shown.trails)) for (const [x, y] of t) trails.add(`${x},${y}`);
  let checked = 0;
  for (let y = 0; y < shown.height; y++) {
    for (let x = 0; x < shown.width; x++) {
      const key = `${x},${y}`;
      let want = null, what = '';
      if (bodies.has(key)) { want = bodies.get(key).color; what = bodies.get(key).id; }
      else if (wallSet.has(key)) { want = colors.wall; what = 'wall'; }
      else if (food.has(key)) { want = colors.food; what = 'food'; }
      else if (!trails.has(key)) { want = colors.free; what = 'free'; }
      if (!want) continue;
      const got = pixels[y][x];
      const close = want.every((v, i) => Math.abs(v - got[i]) <= 3) && got[3] === 255;
      assert.ok(close, `${where}: cell (${x},${y}) should be ${what} ${want}, the canvas shows ${got}`);
      checked++;
    }
  }
  assert.ok(checked > shown.width * shown.height / 2, `${where}: too few cells checked (${checked})`);
}

async function snapshot(page) {
  return page.evaluate(() => {
    umwelt.drawNow();
    const state = umwelt.state();
    const pixels = [];
    for (let y = 0; y < state.height; y++) {
      const row = [];
      for (let x = 0; x < state.width; x++) row.push(umwelt.pixel(x, y));
      pixels.push(row);
    }
    return {state, pixels, colors: umwelt.colors};
  });
}

test('live view, its end, and the replay of its recording', {timeout: 120000}, async () => {
  const dir = s.tempDir('live');
  const recordDir = path.join(dir, 'recordings');
  fs.mkdirSync(recordDir);
  const server = await s.startServer(recordDir);
  const config = path.join(dir, 'session.txtpb');
  fs.writeFileSync(config, `name: "two agents"
maze { builtin: "paper-8x10" }
seed: 7
tick_limit: ${TICKS}
agents: 2
clock { mode: CLOCK_MODE_REALTIME period_ms: 40 }
keyframe_interval: ${KEYFRAMES}
`);
  const id = s.umwelt(['--server', server.address, 'session', 'create', '--config', config]).split('\n')[0].trim();
  const gateway = await s.startGateway(['--server', server.address, 'web', '--window', '10']);
  const rpc = s.grpcClient(server.address);
  const context = await s.launchBrowser();
  const pages = [];
  await s.keepScreenshotsOnFailure('live', () => pages, async () => {
    // Opened while the session waits for its agents.
    const page = await s.openPage(context, `${gateway.url}/#/session/${id}`);
    pages.push(page);
    await s.waitFor('the page to show the waiting session',
        () => page.evaluate(() => umwelt.state().synced));
    s.startAgent('umwelt-el', ['--server', server.address, '--session', id, '--seed', '3']);
    s.startAgent('umwelt-rl', ['--server', server.address, '--session', id, '--scope', '4', '--seed', '5']);

    await s.waitFor('the tick counter to pass 50',
        async () => Number(await page.textContent('#tick')) > 50, 30000);
    const shot = await s.screenshot(page, 'live.png');
    // UMWELT_WEB_SCREENSHOT=docs/web-live.png (from the top of the repository)
    // keeps it for the README.
    if (process.env.UMWELT_WEB_SCREENSHOT) {
      fs.copyFileSync(shot, path.resolve(__dirname, '../..', process.env.UMWELT_WEB_SCREENSHOT));
    }

    // The page's state and pixels at one tick T, against S_T from StreamTicks.
    const snap = await snapshot(page);
    const T = snap.state.tick;
    assert.ok(T > 50);
    assert.equal(snap.state.drawnTick, T, 'the frame drawn is the state shown');
    const upToT = await rpc.streamTicks(id, (ms) => ms.some((m) => m.tick && Number(m.tick.tick) >= T));
    checkState(snap.state, s.stateAt(upToT, T), `live tick ${T}`);
    checkPixels(snap.state, snap.pixels, snap.colors, `live tick ${T}`);

    // Two more browsers: still one gRPC stream for the session.
    for (let i = 0; i < 2; i++) {
      const p = await s.openPage(context, `${gateway.url}/#/session/${id}`);
      pages.push(p);
      await s.waitFor('another page to show ticks', () => p.evaluate(() => umwelt.state().tick > 0));
    }
    const info = await rpc.getSession(id);
    if (info.status === 'EPISODE_STATUS_RUNNING') {
      assert.equal(info.watchers, 1, 'three browsers, one StreamTicks watcher');
    }

    // Left open while the session ends: the page shows the end.
    await s.waitFor('the page to show the end', () => page.evaluate(() => umwelt.state().ended), 30000);
    await page.evaluate(() => umwelt.drawNow());
    const end = await page.evaluate(() => umwelt.state());
    assert.equal(end.tick, TICKS);
    assert.equal(end.status, 'EPISODE_STATUS_TRUNCATED');
    assert.match(await page.textContent('#banner'), /has ended \(TRUNCATED at tick 160\)/);
    assert.match(await page.textContent('#status'), /TRUNCATED/);

    // The scores shown are GetSession's.
    const final = await rpc.getSession(id);
    assert.equal(final.agents.length, 2);
    for (const a of final.agents) {
      const row = await page.$(`#agents tr[data-agent="${a.agentId}"]`);
      assert.ok(row, `a row for ${a.agentId}`);
      const cell = async (f) => (await row.$(`[data-field="${f}"]`)).textContent();
      assert.equal(await cell('food'), String(a.score.food), `${a.agentId} food`);
      assert.equal(await cell('bumps'), String(a.score.bumps), `${a.agentId} bumps`);
      assert.equal(Number(await cell('reward')), Number(Number(a.score.reward).toFixed(2)), `${a.agentId} reward`);
    }
    // Negative valences: every bump and every turn under the paper's valences.
    const all = await rpc.streamTicks(id, null);
    const negative = {};
    for (const m of all) {
      for (const e of (m.tick && m.tick.events) || []) {
        if (e.idle) continue;
        const bad = e.experiment !== 'EXPERIMENT_TYPE_STEP' || !e.success;
        negative[e.agentId] = (negative[e.agentId] || 0) + (bad ? 1 : 0);
      }
    }
    assert.deepEqual(end.negativeValence, negative);
    assert.equal(end.windows, TICKS / 10, 'a window of 10 ticks each');
    // The whole session's final state, and pixels at the end.
    const last = await snapshot(page);
    checkState(last.state, s.stateAt(all, TICKS), 'the end');
    checkPixels(last.state, last.pixels, last.colors, 'the end');

    for (const p of pages) assert.deepEqual(p.consoleErrors, [], 'no console errors');

    // The list: the session, its state and scores, and its recording.
    const list = await s.openPage(context, `${gateway.url}/#/`);
    pages.push(list);
    const row = await list.waitForSelector(`#sessions tr:has(a[href="#/session/${id}"])`);
    assert.match(await row.textContent(), /TRUNCATED/);
    assert.match(await row.textContent(), new RegExp(`${TICKS} / ${TICKS}`));
    await list.waitForSelector(`#recordings a[href="#/recording/${id}.umwrec"]`);
    await list.click(`a[href="#/session/${id}"]`);
    await s.waitFor('the session from the list', () => list.evaluate(() => umwelt.state().tick === 160));

    // The recording, from the server through the gateway: seek to 33.
    const recording = `${id}.umwrec`;
    await s.waitFor('the recording to be complete', async () =>
      (await rpc.getSession(id)).recording.state === 'STATE_COMPLETE');
    const viaServer = await s.openPage(context, `${gateway.url}/#/recording/${recording}`);
    pages.push(viaServer);
    await replayChecks(viaServer, all, 33);

    // The same file with no server at all: umwelt web --recordings DIR.
    const offline = await s.startGateway(['web', '--recordings', recordDir, '--window', '10']);
    const replay = await s.openPage(context, `${offline.url}/#/recording/${recording}`);
    pages.push(replay);
    await replayChecks(replay, all, 77);
    await s.screenshot(replay, 'replay.png');

    // Play to the end at 1000 ticks/s.
    await replay.selectOption('#speed', '1000');
    await replay.click('#play');
    await s.waitFor('the replay to reach the end', () => replay.evaluate(() => umwelt.state().tick === 160));
    await s.waitFor('the end of the recording to show',
        async () => /End of the recording/.test(await replay.textContent('#banner')));
    const played = await snapshot(replay);
    checkState(played.state, s.stateAt(all, TICKS), 'replayed to the end');
    checkPixels(played.state, played.pixels, played.colors, 'replayed to the end');
    assert.deepEqual(played.state.negativeValence, negative);
    // Back to an early tick, then pause and play.
    await seekTo(replay, 3);
    checkState((await snapshot(replay)).state, s.stateAt(all, 3), 'seek back to 3');
    await replay.selectOption('#speed', '30');
    await replay.click('#play');
    await s.waitFor('playing from tick 3', () => replay.evaluate(() => umwelt.state().tick > 8));
    await replay.click('#play');  // pause
    const paused = (await snapshot(replay)).state.tick;
    await new Promise((r) => setTimeout(r, 400));
    const still = await snapshot(replay);
    assert.equal(still.state.tick, paused, 'paused: the tick stays');
    checkState(still.state, s.stateAt(all, paused), `paused at ${paused}`);
    for (const p of pages) assert.deepEqual(p.consoleErrors, [], 'no console errors');
  });
});

async function seekTo(page, tick) {
  await page.fill('#seek-tick', String(tick));
  await page.click('#seek-go');
  await s.waitFor(`the seek to ${tick}`, () => page.evaluate(
      (t) => { const st = umwelt.state(); return st.seek && st.seek.target === t && st.tick === t; }, tick));
}

// Seeks to T: exactly S_T, made from the newest keyframe at or before T and
// the ticks after it; then one step.
async function replayChecks(page, all, T) {
  await s.waitFor('the recording to open', () => page.evaluate(() => umwelt.state().synced));
  await seekTo(page, T);
  const snap = await snapshot(page);
  assert.equal(snap.state.seek.keyframe, Math.floor(T / KEYFRAMES) * KEYFRAMES,
               'from the newest keyframe at or before T');
  checkState(snap.state, s.stateAt(all, T), `seek to ${T}`);
  checkPixels(snap.state, snap.pixels, snap.colors, `seek to ${T}`);
  await page.click('#step');
  await s.waitFor('one step', () => page.evaluate((t) => umwelt.state().tick === t + 1, T));
  const stepped = await snapshot(page);
  checkState(stepped.state, s.stateAt(all, T + 1), `step to ${T + 1}`);
}
