// The trace strip under the maze, in a real headless Chromium: an
// annotating EL agent (umwelt-el --annotate) in a realtime session; the
// strip follows the live ticks with the agent's intentions as brackets,
// the gateway's events carry the annotations, and the replay of the
// recording shows the same strip at the tick it is at, the ticks before
// its keyframe included.
'use strict';
const test = require('node:test');
const assert = require('node:assert/strict');
const fs = require('node:fs');
const path = require('node:path');
const s = require('./support');

const TICKS = 240;
const KEYFRAMES = 50;

test.after(s.stopAll);

// The first `n` events of an SSE stream of the gateway, read with fetch.
async function firstEvents(url, n) {
  const controller = new AbortController();
  const res = await fetch(url, {signal: controller.signal});
  assert.equal(res.status, 200);
  const reader = res.body.getReader();
  const decoder = new TextDecoder();
  const events = [];
  let buf = '';
  while (events.length < n) {
    const {value, done} = await reader.read();
    if (done) break;
    buf += decoder.decode(value, {stream: true});
    let end;
    while ((end = buf.indexOf('\n\n')) >= 0) {
      const block = buf.slice(0, end);
      buf = buf.slice(end + 2);
      const name = /^event: (.*)$/m.exec(block);
      const data = /^data: (.*)$/m.exec(block);
      if (name && data) events.push({name: name[1], data: JSON.parse(data[1])});
    }
  }
  controller.abort();
  return events;
}

const strip = (page) => page.evaluate(() => { umwelt.drawNow(); return umwelt.trace(); });

test('the trace strip follows the agent live and in replay', {timeout: 150000}, async () => {
  const dir = s.tempDir('trace');
  const recordDir = path.join(dir, 'recordings');
  fs.mkdirSync(recordDir);
  const server = await s.startServer(recordDir);
  const config = path.join(dir, 'session.txtpb');
  fs.writeFileSync(config, `name: "an annotating EL agent"
maze { builtin: "paper-8x10" }
seed: 7
tick_limit: ${TICKS}
clock { mode: CLOCK_MODE_REALTIME period_ms: 60 }
keyframe_interval: ${KEYFRAMES}
`);
  const id = s.umwelt(['--server', server.address, 'session', 'create', '--config', config]).split('\n')[0].trim();
  const gateway = await s.startGateway(['--server', server.address, 'web']);
  const context = await s.launchBrowser();
  const pages = [];
  await s.keepScreenshotsOnFailure('trace', () => pages, async () => {
    const page = await s.openPage(context, `${gateway.url}/#/session/${id}`);
    pages.push(page);
    await s.waitFor('the page to show the session',
        () => page.evaluate(() => umwelt.state().synced));
    // With the world's seed 7, agent seed 7 soon intends composites.
    s.startAgent('umwelt-el', ['--server', server.address, '--session', id, '--seed', '7',
                               '--annotate']);

    // Live: the strip advances with the ticks, every column annotated,
    // brackets over the intentions.
    await s.waitFor('ten ticks in the strip', async () => (await strip(page)).columns >= 10, 30000);
    const early = await strip(page);
    assert.equal(early.agent, 'agent-1');
    assert.equal(early.annotated, early.columns, 'every tick of the agent carries its annotation');
    assert.ok(early.brackets > 0, 'brackets over the intentions');
    await s.waitFor('the strip to advance', async () => (await strip(page)).last > early.last + 20, 30000);
    const later = await strip(page);
    assert.ok(later.columns > early.columns);
    assert.equal(later.drawnTick, later.last + 1, 'the strip ends at the tick shown');
    await s.waitFor('a full strip', async () => (await strip(page)).columns === 100, 30000);
    const full = await strip(page);
    assert.equal(full.first, full.last - 99);
    // A glyph was drawn in the newest column.
    assert.ok(await page.evaluate(() => umwelt.stripGlyphInk(99)) > 10, 'the newest glyph');
    const shot = await s.screenshot(page, 'trace-live.png');
    // UMWELT_WEB_TRACE_SCREENSHOT=docs/web-trace.png keeps it for the docs.
    if (process.env.UMWELT_WEB_TRACE_SCREENSHOT) {
      const box = await page.locator('.stage').boundingBox();
      const panel = await page.locator('#trace-panel').boundingBox();
      await page.screenshot({
        path: path.resolve(__dirname, '../..', process.env.UMWELT_WEB_TRACE_SCREENSHOT),
        clip: {x: 0, y: box.y - 8, width: 1280, height: panel.y + panel.height - box.y + 16},
      });
    }
    assert.ok(fs.existsSync(shot));

    // The gateway's feed: a new viewer gets the keyframe, the meter and the
    // trace of the ticks before it; ticks carry the annotation.
    const events = await firstEvents(`${gateway.url}/api/sessions/${id}/stream`, 5);
    assert.deepEqual(events.slice(0, 3).map((e) => e.name), ['keyframe', 'meter', 'trace']);
    const held = events[2].data.ticks;
    assert.ok(held.length > 0 && held.length <= 100, `trace of ${held.length} ticks`);
    assert.ok(held.every((t) => t.events[0].annotation && t.events[0].annotation.text));
    const tick = events.find((e) => e.name === 'tick');
    assert.ok(tick, 'a tick event');
    const note = tick.data.tick.events[0].annotation;
    assert.ok(note.text && note.values.some((v) => v.name === 'length'), JSON.stringify(note));

    await s.waitFor('the end', () => page.evaluate(() => umwelt.state().ended), 60000);

    // The replay: seek past a keyframe, and the strip holds the 100 ticks
    // up to the cursor, those before the keyframe included.
    const name = `${id}.umwrec`;
    await s.waitFor('the recording to be listed',
        async () => fs.existsSync(path.join(recordDir, name)), 20000);
    const replay = await s.openPage(context, `${gateway.url}/#/recording/${name}`);
    pages.push(replay);
    await s.waitFor('the replay to show the recording',
        () => replay.evaluate(() => umwelt.state().synced && !!umwelt.player()));
    await replay.fill('#seek-tick', '180');
    await replay.click('#seek-go');
    await s.waitFor('the seek', () => replay.evaluate(() => umwelt.state().tick === 180));
    let r = await strip(replay);
    assert.deepEqual({first: r.first, last: r.last, columns: r.columns, annotated: r.annotated},
                     {first: 80, last: 179, columns: 100, annotated: 100});
    assert.ok(r.brackets > 0);
    await replay.click('#step');
    await s.waitFor('a step', () => replay.evaluate(() => umwelt.state().tick === 181));
    r = await strip(replay);
    assert.equal(r.last, 180);
    assert.equal(r.columns, 100);
    await s.screenshot(replay, 'trace-replay.png');
    assert.deepEqual(page.consoleErrors.concat(replay.consoleErrors), []);
    // Nothing was fetched from anywhere but the gateway.
    for (const u of page.urls.concat(replay.urls)) {
      assert.ok(u.startsWith(gateway.url) || u.startsWith('data:'), u);
    }
  });
});
