// The frame rate of the live view with 64 agents on a 256x256 maze, in a
// real headless Chromium (software rendering, --disable-gpu). The agents
// are driven from here over one ExperimentStream, one batch of 64
// experiments per tick, on a realtime clock of about 60 ticks a second:
// faster than the page redraws, so the frame rate is the page's own.
'use strict';
const test = require('node:test');
const assert = require('node:assert/strict');
const fs = require('node:fs');
const path = require('node:path');
const s = require('./support');

const AGENTS = 64;
const SIDE = 256;

test.after(s.stopAll);

// Plays every agent until the session ends: a step 70 % of the time, else
// a turn.
function drive(rpc, joins) {
  const call = rpc.experimentStream();
  const seq = joins.map(() => 0);
  let tick = Number(joins[0].nextTick);
  let stopped = false;
  const send = () => {
    if (stopped) return;
    call.write({experiments: joins.map((j, i) => {
      const r = Math.random();
      return {sessionId: j.sessionId, agentId: j.agentId, agentToken: j.agentToken,
              tick: String(tick), seq: String(++seq[i]),
              experiment: r < 0.7 ? 'EXPERIMENT_TYPE_STEP' : r < 0.85 ? 'EXPERIMENT_TYPE_TURN_LEFT'
                                                          : 'EXPERIMENT_TYPE_TURN_RIGHT'};
    })});
  };
  call.on('data', (resp) => {
    let next = null;
    for (const o of resp.outcomes) {
      if (o.result) {
        next = Math.max(next || 0, Number(o.result.tick) + 1);
        if (o.result.status !== 'EPISODE_STATUS_RUNNING') stopped = true;
      } else if (o.error) {
        // A tick missed: the error names the open one.
        const m = /the open tick of session \S+ is (\d+)/.exec(o.error.message);
        if (/has ended/.test(o.error.message)) stopped = true;
        if (m) next = Math.max(next || 0, Number(m[1]));
      }
    }
    tick = next === null ? tick + 1 : next;
    send();
  });
  call.on('error', () => { stopped = true; });
  send();
  return {stop: () => { stopped = true; call.end(); }};
}

test('64 agents on a 256x256 maze: the frame rate and the lag', {timeout: 120000}, async () => {
  const dir = s.tempDir('perf');
  const server = await s.startServer(null, ['--max-agents-per-session', String(AGENTS)]);
  const config = path.join(dir, 'session.txtpb');
  fs.writeFileSync(config, `name: "64 agents, 256x256"
maze { generated { width: ${SIDE} height: ${SIDE} seed: 3 } }
seed: 11
tick_limit: 2000
agents: ${AGENTS}
food { initial: 800 batch: 60 period: 10 }
clock { mode: CLOCK_MODE_REALTIME period_ms: 16 }
`);
  const id = s.umwelt(['--server', server.address, 'session', 'create', '--config', config]).split('\n')[0].trim();
  const rpc = s.grpcClient(server.address);
  const joins = [];
  for (let i = 0; i < AGENTS; i++) joins.push(await rpc.join(id));
  const gateway = await s.startGateway(['--server', server.address, 'web']);
  const context = await s.launchBrowser();
  const driver = drive(rpc, joins);
  let page = null;
  try {
    await s.keepScreenshotsOnFailure('perf', () => (page ? [page] : []), async () => {
      page = await s.openPage(context, `${gateway.url}/#/session/${id}`);
      await s.waitFor('the view to run', async () => Number(await page.textContent('#tick')) > 60, 60000);
      const before = await page.evaluate(() => ({stats: umwelt.stats(), t: performance.now(), tick: umwelt.state().tick}));
      const lags = [];
      for (let i = 0; i < 12; i++) {
        await new Promise((r) => setTimeout(r, 500));
        const [shown, info] = await Promise.all([
          page.evaluate(() => umwelt.state().drawnTick), rpc.getSession(id)]);
        lags.push(Number(info.tick) - shown);
      }
      const after = await page.evaluate(() => ({stats: umwelt.stats(), t: performance.now(), tick: umwelt.state().tick,
                                                 geometry: umwelt.geometry(), bodies: umwelt.state().bodies.length}));
      const seconds = (after.t - before.t) / 1000;
      const fps = (after.stats.frames - before.stats.frames) / seconds;
      const tps = (after.tick - before.tick) / seconds;
      const lag = Math.max(...lags);
      const line = `web perf: ${AGENTS} agents on ${SIDE}x${SIDE} (${after.geometry.cell}px cells, ` +
          `canvas ${after.geometry.width}x${after.geometry.height}): ${fps.toFixed(1)} frames/s (cap 30), ` +
          `${after.stats.drawMs.toFixed(2)} ms per frame (table ${after.stats.tableMs.toFixed(2)} ms, ` +
          `charts ${after.stats.chartMs.toFixed(2)} ms), ${after.stats.animationFrames} animation frames ` +
          `in the last second, ${tps.toFixed(1)} ticks/s shown, ` +
          `lag behind the server at most ${lag} ticks, ${after.stats.keyframes} keyframes received`;
      console.log(line);
      fs.mkdirSync(s.artifacts, {recursive: true});
      fs.writeFileSync(path.join(s.artifacts, 'perf.txt'), line + '\n');
      await s.screenshot(page, 'perf.png');
      assert.equal(after.bodies, AGENTS);
      // The floor allows for a machine shared with other builds.
      assert.ok(fps >= 15, line);
      assert.ok(fps <= 31, `redrawn at most 30 times a second: ${line}`);
      assert.ok(lag <= 15, `never falling behind: ${line}`);
      assert.deepEqual(page.consoleErrors, []);
    });
  } finally {
    driver.stop();
  }
});
