#!/usr/bin/env node
// An enactive agent for Umwelt in Node.js: plays a session through a real
// umwelt-server over gRPC, with a rule set that uses nothing but the results
// of its own experiments.
//
// @grpc/grpc-js and @grpc/proto-loader come from npm (package-lock.json;
// deploy/install-deps.sh runs `npm ci` here). The .proto files are loaded at
// run time from proto/ of this checkout, or from --proto DIR /
// UMWELT_PROTO_DIR.
//
//   node agents/node/umwelt-agent.js --create --ticks 300 --seed 7
//   node agents/node/umwelt-agent.js --session s-0001-3fd4b1
//
// Exit status: 0 when the episode ended (TRUNCATED or CLOSED), 1 when an RPC
// failed or the server cannot be used, 2 for a usage error.
//
// The policy and its random draws are specified in docs/agents.md ("The
// example agents"); agents/python/umwelt_agent.py implements the same one, so
// with equal seeds both make the same choices.
'use strict';

const fs = require('node:fs');
const path = require('node:path');
const { parseArgs } = require('node:util');

const PROG = 'umwelt-agent.js';
const PROTOCOL = 'umwelt.v1';
// The protocol revision this agent was written against.
const PROTOCOL_REVISION = 1;
const EXIT_OK = 0;
const EXIT_RPC = 1;
const EXIT_USAGE = 2;

// ExperimentType numbers (umwelt/v1/world.proto), as the policy uses them.
const STEP = 1;
const TURN_LEFT = 2;
const TURN_RIGHT = 3;
const EXPERIMENTS = [STEP, TURN_LEFT, TURN_RIGHT];
const EXPERIMENT_NAMES = { [STEP]: 'step', [TURN_LEFT]: 'turn_left', [TURN_RIGHT]: 'turn_right' };
// The enum names proto-loader uses (enums: String).
const WIRE_EXPERIMENT = {
  [STEP]: 'EXPERIMENT_TYPE_STEP',
  [TURN_LEFT]: 'EXPERIMENT_TYPE_TURN_LEFT',
  [TURN_RIGHT]: 'EXPERIMENT_TYPE_TURN_RIGHT',
};
const FROM_WIRE_EXPERIMENT = Object.fromEntries(
  Object.entries(WIRE_EXPERIMENT).map(([n, name]) => [name, Number(n)]));
const ENDED = new Set(['EPISODE_STATUS_TRUNCATED', 'EPISODE_STATUS_CLOSED']);
const shortStatus = (s) => String(s).replace(/^EPISODE_STATUS_/, '');

// Valences of the primitive interactions, in tenths (the paper's defaults:
// step ok +10, step fails -1, either turn -0.3); integers keep sums exact.
function valenceTenths(experiment, success) {
  if (experiment === STEP) return success ? 100 : -10;
  return -3;
}

// 10 for 100, -0.3 for -3, 5210.3 for 52103: no float rounding.
function formatTenths(tenths) {
  const sign = tenths < 0 ? '-' : '';
  const a = Math.abs(tenths);
  const whole = Math.floor(a / 10);
  const frac = a % 10;
  return frac ? `${sign}${whole}.${frac}` : `${sign}${whole}`;
}

// --- The project's RNG (docs/determinism.md), with BigInt -----------------

const M64 = (1n << 64n) - 1n;

function splitmix64(state) {
  state = (state + 0x9e3779b97f4a7c15n) & M64;
  let z = state;
  z = ((z ^ (z >> 30n)) * 0xbf58476d1ce4e5b9n) & M64;
  z = ((z ^ (z >> 27n)) * 0x94d049bb133111ebn) & M64;
  return [state, z ^ (z >> 31n)];
}

const rotl = (x, k) => ((x << k) | (x >> (64n - k))) & M64;

// xoshiro256** seeded through SplitMix64, with the Uniform(n) and
// Bernoulli(p) distributions of docs/determinism.md.
class Rng {
  // seed: a BigInt in [0, 2^64); or state: four BigInts.
  constructor(seed = 0n, state = undefined) {
    if (state !== undefined) {
      this.s = state.map(BigInt);
      return;
    }
    let t = BigInt(seed) & M64;
    this.s = [];
    for (let i = 0; i < 4; i++) {
      let out;
      [t, out] = splitmix64(t);
      this.s.push(out);
    }
  }

  next() {
    const s = this.s;
    const result = (rotl((s[1] * 5n) & M64, 7n) * 9n) & M64;
    const t = (s[1] << 17n) & M64;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = rotl(s[3], 45n);
    return result;
  }

  // An integer in [0, n) without bias (Lemire's multiply-shift): a Number
  // for a Number n, a BigInt for a BigInt n (up to 2^64 - 1).
  uniform(n) {
    const bn = BigInt(n);
    const out = typeof n === 'bigint' ? (x) => x : Number;
    if (bn === 0n) return out(0n);
    let m = this.next() * bn;
    let low = m & M64;
    if (low < bn) {
      const threshold = ((1n << 64n) - bn) % bn;
      while (low < threshold) {
        m = this.next() * bn;
        low = m & M64;
      }
    }
    return out(m >> 64n);
  }

  uniformReal() {
    return Number(this.next() >> 11n) / 2 ** 53;
  }

  bernoulli(p) {
    return this.uniformReal() < p;
  }
}

// Enactive rules over the results of the agent's own experiments.
//
// Each decision draws Bernoulli(alpha); when it holds, the experiment is
// EXPERIMENTS[Uniform(3)] (exploration). Otherwise:
//  * first decision, after a successful step, or after a turn: step;
//  * after a bump (failed step) that followed a turn: the same turn again
//    (that side did not open a way; turning back would face the wall);
//  * after another bump: turn to the preferred side -- the side whose turn
//    was last followed by a successful step -- when Bernoulli(0.75) holds,
//    else to the other side; with no preferred side yet, left or right by
//    Uniform(2) (0 = left).
class Policy {
  constructor(rng, alpha) {
    this.rng = rng;
    this.alpha = alpha;
    this.last = null; // {experiment, success} of the last result
    this.beforeLast = null; // the experiment of the result before it
    this.preferred = null; // TURN_LEFT, TURN_RIGHT or null
  }

  decide() {
    if (this.rng.bernoulli(this.alpha)) {
      return EXPERIMENTS[this.rng.uniform(EXPERIMENTS.length)];
    }
    if (this.last === null || this.last.experiment !== STEP || this.last.success) return STEP;
    if (this.beforeLast === TURN_LEFT || this.beforeLast === TURN_RIGHT) return this.beforeLast;
    if (this.preferred === null) return [TURN_LEFT, TURN_RIGHT][this.rng.uniform(2)];
    if (this.rng.bernoulli(Policy.PREFER)) return this.preferred;
    return this.preferred === TURN_LEFT ? TURN_RIGHT : TURN_LEFT;
  }

  observe(experiment, success) {
    const previous = this.last ? this.last.experiment : null;
    if (experiment === STEP && success && (previous === TURN_LEFT || previous === TURN_RIGHT)) {
      this.preferred = previous;
    }
    this.beforeLast = previous;
    this.last = { experiment, success };
  }
}
Policy.PREFER = 0.75;

// --- Metrics ---------------------------------------------------------------

// The metrics CSV (--metrics-out): a header, one row per result (kind
// "tick") in tick order, then one "summary" row. The columns are a subset of
// the C++ harness's (agents/harness/metrics.h), with the same meaning:
//   kind,tick,seq,experiment,success,valence,negative,bump,step,food,idle
// food is empty on tick rows (an enactive body is not told); on the summary
// row tick is the number of tick rows, seq the last one, success, negative,
// bump and step are counts, valence the sum, and food and idle the server's
// counts (GetSession -> AgentInfo.score).
class MetricsCsv {
  constructor(file) {
    this.fd = fs.openSync(file, 'w');
    fs.writeSync(this.fd, MetricsCsv.HEADER);
  }

  tick(tick, seq, experiment, success, tenths) {
    const bump = experiment === STEP && !success ? 1 : 0;
    const step = experiment === STEP && success ? 1 : 0;
    fs.writeSync(this.fd, `tick,${tick},${seq},${EXPERIMENT_NAMES[experiment]},${success ? 1 : 0},` +
      `${formatTenths(tenths)},${tenths < 0 ? 1 : 0},${bump},${step},,0\n`);
  }

  summary(t, food, idles) {
    fs.writeSync(this.fd, `summary,${t.results},${t.lastSeq},,${t.successes},` +
      `${formatTenths(t.valence)},${t.negatives},${t.bumps},${t.steps},${food},${idles}\n`);
    fs.closeSync(this.fd);
  }
}
MetricsCsv.HEADER = 'kind,tick,seq,experiment,success,valence,negative,bump,step,food,idle\n';

// --- Errors ----------------------------------------------------------------

// Ends the run with an exit status and a sentence for people.
class AgentError extends Error {
  constructor(message, status = EXIT_RPC) {
    super(message);
    this.status = status;
  }
}

let grpc = null; // loaded in main(), so that the policy needs no node_modules

function codeName(code) {
  const name = grpc && Object.keys(grpc.status).find((k) => grpc.status[k] === code);
  return name || `code ${code}`;
}

// AgentError naming the call, the gRPC status code and the server's sentence.
function rpcError(what, error) {
  return new AgentError(`${what} failed: ${codeName(error.code)}: ${error.details || error.message}`);
}

// --- The experiment stream -------------------------------------------------

// One agent's experiments on AgentService.ExperimentStream: one request per
// experiment, each answered with one outcome. When the stream breaks
// (UNAVAILABLE) it opens a new one and sends the same experiment again, with
// the same (tick, seq): the server applies it at most once and answers it
// with the same Result.
class ExperimentStream {
  constructor(client, waitS, maxReconnects, log) {
    this.client = client;
    this.waitS = waitS;
    this.maxReconnects = maxReconnects;
    this.log = log;
    this.call = null;
    this.inbox = null;
    this.reconnects = 0;
  }

  open() {
    // No deadline on the stream itself (it lasts the whole episode); every
    // answer has one instead (waitS in send()).
    const call = this.client.ExperimentStream();
    const inbox = { items: [], waiter: null };
    const push = (item) => {
      if (inbox.waiter) {
        const w = inbox.waiter;
        inbox.waiter = null;
        w(item);
      } else {
        inbox.items.push(item);
      }
    };
    call.on('data', (response) => push({ response }));
    call.on('error', (error) => push({ error }));
    call.on('end', () => push({ end: true }));
    this.call = call;
    this.inbox = inbox;
  }

  close() {
    if (this.call) {
      this.call.cancel();
      this.call = null;
    }
  }

  next() {
    const inbox = this.inbox;
    if (inbox.items.length) return Promise.resolve(inbox.items.shift());
    return new Promise((resolve) => {
      const timer = setTimeout(() => {
        inbox.waiter = null;
        resolve({ timeout: true });
      }, this.waitS * 1000);
      inbox.waiter = (item) => {
        clearTimeout(timer);
        resolve(item);
      };
    });
  }

  // The ExperimentOutcome of one experiment.
  async send(experiment) {
    let failures = 0;
    for (;;) {
      if (!this.call) this.open();
      this.call.write({ experiments: [experiment] });
      const item = await this.next();
      if (item.response) {
        const outcomes = item.response.outcomes;
        if (outcomes.length !== 1) {
          throw new AgentError(`ExperimentStream answered one experiment with ${outcomes.length} outcomes`);
        }
        return outcomes[0];
      }
      this.close();
      if (item.timeout) {
        throw new AgentError(`ExperimentStream failed: DEADLINE_EXCEEDED: no answer for tick ` +
          `${experiment.tick} within ${this.waitS} s (see --wait)`);
      }
      if (item.end) {
        throw new AgentError('ExperimentStream failed: the server ended the stream before ' +
          `answering the experiment for tick ${experiment.tick}`);
      }
      if (item.error.code !== grpc.status.UNAVAILABLE || failures >= this.maxReconnects) {
        throw rpcError('ExperimentStream', item.error);
      }
      failures += 1;
      this.reconnects += 1;
      const delay = Math.min(0.1 * 2 ** failures, 2.0);
      this.log(`stream lost (${codeName(item.error.code)}: ${item.error.details}); re-sending tick ` +
        `${experiment.tick} seq ${experiment.seq} in ${delay} s ` +
        `(attempt ${failures} of ${this.maxReconnects})`);
      await new Promise((r) => setTimeout(r, delay * 1000));
    }
  }
}

// --- The run ---------------------------------------------------------------

const USAGE = `usage: ${PROG} [--server HOST:PORT] (--session ID | --create [--ticks N])
                       [--seed N] [--alpha A] [--name TEXT] [--metrics-out FILE]
                       [--proto DIR] [--timeout S] [--wait S] [--reconnects N]
                       [--tls-ca FILE [--tls-cert FILE --tls-key FILE]
                        [--tls-server-name NAME]] [--admin-token-file FILE]

An enactive agent that plays an Umwelt session over gRPC (ExperimentStream)
using only the results of its experiments.

  --server HOST:PORT   the server (default 127.0.0.1:50051)
  --session ID         join this session
  --create             create a session (the paper's defaults, --ticks) and join it
  --ticks N            with --create: the tick limit (default: the server's, 1000)
  --seed N             the agent's RNG seed, 0 ... 2^64-1 (default 1)
  --alpha A            probability of a random experiment, 0 ... 1 (default 0.1)
  --name TEXT          a label for people, shown by the server
                       (default 'node enactive rules')
  --metrics-out FILE   write the metrics CSV here
  --proto DIR          the .proto files (default: $UMWELT_PROTO_DIR, else proto/
                       of this checkout)
  --timeout S          deadline of each unary call, seconds (default 10)
  --wait S             longest wait for one result, seconds, including the wait
                       for other agents to join (default 120)
  --reconnects N       times in a row a broken stream is re-opened (default 5)
  --tls-ca FILE        connect with TLS; the server's certificate must be signed
                       by a CA in this PEM file
  --tls-cert FILE      PEM client certificate, for servers that require one
  --tls-key FILE       PEM private key of --tls-cert
  --tls-server-name NAME  the name to check in the server's certificate instead
                       of the host of --server
  --admin-token-file FILE  the server's admin token (for --create)

Exit status: 0 the episode ended (TRUNCATED or CLOSED); 1 an RPC failed or the
server cannot be used; 2 usage error.
`;

function usageError(message) {
  return new AgentError(`${message}\n${USAGE.split('\n\n')[0]}`, EXIT_USAGE);
}

function parseCommandLine(argv) {
  let parsed;
  try {
    parsed = parseArgs({
      args: argv,
      strict: true,
      allowPositionals: false,
      options: {
        server: { type: 'string', default: '127.0.0.1:50051' },
        session: { type: 'string' },
        create: { type: 'boolean', default: false },
        ticks: { type: 'string' },
        seed: { type: 'string', default: '1' },
        alpha: { type: 'string', default: '0.1' },
        name: { type: 'string', default: 'node enactive rules' },
        'metrics-out': { type: 'string' },
        proto: { type: 'string' },
        timeout: { type: 'string', default: '10' },
        wait: { type: 'string', default: '120' },
        reconnects: { type: 'string', default: '5' },
        'tls-ca': { type: 'string' },
        'tls-cert': { type: 'string' },
        'tls-key': { type: 'string' },
        'tls-server-name': { type: 'string' },
        'admin-token-file': { type: 'string' },
        help: { type: 'boolean', short: 'h', default: false },
      },
    }).values;
  } catch (error) {
    throw usageError(error.message);
  }
  if (parsed.help) return { help: true };
  const integer = (flag, text, min) => {
    if (!/^\d+$/.test(text) || Number(text) < min || !Number.isSafeInteger(Number(text))) {
      throw usageError(`--${flag} must be an integer of at least ${min}, not '${text}'`);
    }
    return Number(text);
  };
  const positive = (flag, text) => {
    const x = Number(text);
    if (text.trim() === '' || !Number.isFinite(x) || !(x > 0)) {
      throw usageError(`--${flag} must be a positive number of seconds, not '${text}'`);
    }
    return x;
  };
  if ((parsed.session === undefined) === !parsed.create) {
    throw usageError('give exactly one of --session ID and --create');
  }
  if (parsed.ticks !== undefined && !parsed.create) throw usageError('--ticks needs --create');
  if (!/^\d+$/.test(parsed.seed) || BigInt(parsed.seed) > M64) {
    throw usageError(`--seed must be in 0 ... 2^64-1, not '${parsed.seed}'`);
  }
  if ((parsed['tls-cert'] === undefined) !== (parsed['tls-key'] === undefined)) {
    throw usageError('--tls-cert and --tls-key go together');
  }
  if ((parsed['tls-cert'] !== undefined || parsed['tls-server-name'] !== undefined) &&
      parsed['tls-ca'] === undefined) {
    throw usageError('--tls-cert, --tls-key and --tls-server-name need --tls-ca');
  }
  const alpha = Number(parsed.alpha);
  if (parsed.alpha.trim() === '' || !(alpha >= 0 && alpha <= 1)) {
    throw usageError(`--alpha must be in 0 ... 1, not '${parsed.alpha}'`);
  }
  return {
    server: parsed.server,
    session: parsed.session,
    create: parsed.create,
    ticks: parsed.ticks === undefined ? undefined : integer('ticks', parsed.ticks, 1),
    seed: BigInt(parsed.seed),
    alpha,
    name: parsed.name,
    metricsOut: parsed['metrics-out'],
    proto: parsed.proto || process.env.UMWELT_PROTO_DIR || path.join(__dirname, '..', '..', 'proto'),
    timeout: positive('timeout', parsed.timeout),
    wait: positive('wait', parsed.wait),
    reconnects: integer('reconnects', parsed.reconnects, 0),
    tlsCa: parsed['tls-ca'],
    tlsCert: parsed['tls-cert'],
    tlsKey: parsed['tls-key'],
    tlsServerName: parsed['tls-server-name'],
    adminTokenFile: parsed['admin-token-file'],
  };
}

// The bytes of a file a flag names; a usage error naming both otherwise.
function readFlagFile(flag, file, mustContain) {
  let data;
  try {
    data = fs.readFileSync(file);
  } catch (error) {
    throw new AgentError(`${flag} ${file}: ${error.code === 'ENOENT' ? 'no such file' : error.message}`,
      EXIT_USAGE);
  }
  if (mustContain && !data.includes(mustContain)) {
    throw new AgentError(`${flag} ${file}: holds no PEM ${mustContain.replace(/-/g, '').trim()}`,
      EXIT_USAGE);
  }
  return data;
}

// Plaintext, or TLS when --tls-ca is given; and the channel options.
function channelCredentials(options) {
  if (options.tlsCa === undefined) return { credentials: grpc.credentials.createInsecure(), channel: {} };
  const ca = readFlagFile('--tls-ca', options.tlsCa, '-----BEGIN CERTIFICATE-----');
  let key = null;
  let cert = null;
  if (options.tlsCert !== undefined) {
    cert = readFlagFile('--tls-cert', options.tlsCert, '-----BEGIN CERTIFICATE-----');
    key = readFlagFile('--tls-key', options.tlsKey, 'PRIVATE KEY-----');
  }
  const channel = {};
  if (options.tlsServerName !== undefined) {
    channel['grpc.ssl_target_name_override'] = options.tlsServerName;
    channel['grpc.default_authority'] = options.tlsServerName;
  }
  return { credentials: grpc.credentials.createSsl(ca, key, cert), channel };
}

// The call metadata of CreateSession: the admin token, if one is given.
function adminMetadata(options) {
  const metadata = new grpc.Metadata();
  if (options.adminTokenFile !== undefined) {
    const token = readFlagFile('--admin-token-file', options.adminTokenFile, null).toString().trim();
    if (token === '') {
      throw new AgentError(`--admin-token-file ${options.adminTokenFile}: the file holds no token`,
        EXIT_USAGE);
    }
    metadata.set('authorization', `Bearer ${token}`);
  }
  return metadata;
}

function loadProtocol(protoDir) {
  let protoLoader;
  try {
    grpc = require('@grpc/grpc-js');
    protoLoader = require('@grpc/proto-loader');
  } catch (error) {
    throw new AgentError(`cannot load @grpc/grpc-js and @grpc/proto-loader (${error.code || error.message}); ` +
      `run deploy/install-deps.sh, or npm ci in ${__dirname}`, EXIT_USAGE);
  }
  const main = path.join(protoDir, 'umwelt', 'v1', 'umwelt.proto');
  if (!fs.existsSync(main)) {
    throw new AgentError(`no ${main}; pass the repository's proto/ with --proto DIR or UMWELT_PROTO_DIR`,
      EXIT_USAGE);
  }
  const definition = protoLoader.loadSync('umwelt/v1/umwelt.proto', {
    includeDirs: [protoDir],
    keepCase: true, // field names as in the .proto files
    longs: String, // uint64 as decimal strings; ticks fit a Number
    enums: String,
    defaults: true,
    oneofs: true, // ExperimentOutcome.outcome names the field that is set
  });
  return grpc.loadPackageDefinition(definition).umwelt.v1;
}

class Agent {
  constructor(options, v1) {
    this.options = options;
    const { credentials, channel } = channelCredentials(options);
    this.servers = new v1.ServerService(options.server, credentials, channel);
    this.sessions = new v1.SessionService(options.server, credentials, channel);
    this.agents = new v1.AgentService(options.server, credentials, channel);
    this.join = null;
  }

  log(text) {
    process.stderr.write(`${PROG}: ${text}\n`);
  }

  unary(client, method, request, timeoutS = this.options.timeout, metadata = new grpc.Metadata()) {
    return new Promise((resolve, reject) => {
      client[method](request, metadata, { deadline: Date.now() + timeoutS * 1000 }, (error, response) => {
        if (error) reject(rpcError(method, error));
        else resolve(response);
      });
    });
  }

  async checkServer() {
    const info = await this.unary(this.servers, 'GetServerInfo', {});
    if (info.protocol !== PROTOCOL || info.protocol_revision < PROTOCOL_REVISION) {
      throw new AgentError(`the server at ${this.options.server} speaks '${info.protocol}' revision ` +
        `${info.protocol_revision}; this agent needs '${PROTOCOL}' revision ${PROTOCOL_REVISION} or later`);
    }
  }

  async sessionInfo(sessionId) {
    return (await this.unary(this.sessions, 'GetSession', { session_id: sessionId })).session;
  }

  async run() {
    const o = this.options;
    await this.checkServer();
    let metrics = null;
    if (o.metricsOut) {
      try {
        metrics = new MetricsCsv(o.metricsOut);
      } catch (error) {
        throw new AgentError(`cannot write the metrics to ${o.metricsOut}: ${error.message}`, EXIT_USAGE);
      }
    }
    let sessionId = o.session;
    if (o.create) {
      const config = { name: `${o.name} (created by ${PROG})` };
      if (o.ticks !== undefined) config.tick_limit = String(o.ticks);
      const created = await this.unary(this.sessions, 'CreateSession', { config },
        this.options.timeout, adminMetadata(this.options));
      sessionId = created.session.session_id;
      process.stdout.write(`session ${sessionId}\n`);
    }

    const join = await this.unary(this.agents, 'Join',
      { session_id: sessionId, name: o.name, body: { enactive: {} } });
    this.join = join;
    const offered = new Set(join.body.experiments);
    const missing = EXPERIMENTS.filter((e) => !offered.has(WIRE_EXPERIMENT[e])).map((e) => EXPERIMENT_NAMES[e]);
    if (missing.length) throw new AgentError(`the body offered by ${sessionId} lacks ${missing.join(', ')}`);
    process.stdout.write(`joined ${sessionId} as ${join.agent_id}: tick ${join.next_tick} of ` +
      `${join.tick_limit}, seed ${o.seed}, alpha ${o.alpha}\n`);
    if (join.status === 'EPISODE_STATUS_WAITING') {
      this.log(`${sessionId} is WAITING for more agents to join; the first result comes when they have`);
    }

    const t = { results: 0, successes: 0, steps: 0, bumps: 0, turns: 0, negatives: 0, valence: 0, lastSeq: 0 };
    const policy = new Policy(new Rng(o.seed), o.alpha);
    const stream = new ExperimentStream(this.agents, o.wait, o.reconnects, (s) => this.log(s));
    this.stream = stream;
    let status = join.status;
    let tick = Number(join.next_tick);
    let seq = 0;
    let missed = 0;
    try {
      let experiment = ENDED.has(status) ? null : policy.decide();
      while (experiment !== null) {
        seq += 1;
        const outcome = await stream.send({
          session_id: sessionId, agent_id: join.agent_id, agent_token: join.agent_token,
          tick: String(tick), seq: String(seq), experiment: WIRE_EXPERIMENT[experiment],
        });
        if (outcome.outcome === 'error') {
          const error = outcome.error;
          if (error.code !== grpc.status.FAILED_PRECONDITION) {
            throw new AgentError(`Experiment for tick ${tick} failed: ${codeName(error.code)}: ${error.message}`);
          }
          // The session ended, or the tick resolved without us (lockstep
          // deadline, realtime period): ask where it is.
          const info = await this.sessionInfo(sessionId);
          if (ENDED.has(info.status)) {
            status = info.status;
            break;
          }
          if (info.status === 'EPISODE_STATUS_RUNNING' && Number(info.tick) > tick) {
            missed += Number(info.tick) - tick;
            tick = Number(info.tick);
            continue; // the same decision, for the open tick
          }
          throw new AgentError(`Experiment for tick ${tick} failed: FAILED_PRECONDITION: ${error.message}`);
        }
        const result = outcome.result;
        const exp = FROM_WIRE_EXPERIMENT[result.experiment];
        const tenths = valenceTenths(exp, result.success);
        t.results += 1;
        t.successes += result.success ? 1 : 0;
        t.steps += exp === STEP && result.success ? 1 : 0;
        t.bumps += exp === STEP && !result.success ? 1 : 0;
        t.turns += exp !== STEP ? 1 : 0;
        t.negatives += tenths < 0 ? 1 : 0;
        t.valence += tenths;
        t.lastSeq = Number(result.seq);
        if (metrics) metrics.tick(result.tick, result.seq, exp, result.success, tenths);
        policy.observe(exp, result.success);
        status = result.status;
        if (ENDED.has(status)) break;
        tick = Number(result.tick) + 1;
        experiment = policy.decide();
      }
    } finally {
      stream.close();
    }

    const info = await this.sessionInfo(sessionId);
    const mine = info.agents.find((a) => a.agent_id === join.agent_id);
    if (!mine) throw new AgentError(`GetSession of ${sessionId} does not list ${join.agent_id}`);
    const score = mine.score;
    if (metrics) metrics.summary(t, score.food, score.idles);
    process.stdout.write(`summary: session=${sessionId} agent=${join.agent_id} ` +
      `status=${shortStatus(status)} ticks=${t.results} steps=${t.steps} bumps=${t.bumps} ` +
      `turns=${t.turns} negative=${t.negatives} valence=${formatTenths(t.valence)} ` +
      `food=${score.food} idles=${score.idles} missed=${missed} reconnects=${stream.reconnects}\n`);
  }

  // Best effort, after a failure or a signal: a body that is gone never
  // makes a lockstep session wait for it again.
  async leave(timeoutS = 3) {
    if (!this.join) return;
    if (this.stream) this.stream.close();
    const j = this.join;
    this.join = null;
    try {
      await this.unary(this.agents, 'Leave',
        { session_id: j.session_id, agent_id: j.agent_id, agent_token: j.agent_token },
        Math.min(this.options.timeout, timeoutS));
    } catch (_) {
      // Nothing more to do: the session idles an absent agent anyway.
    }
  }

  close() {
    for (const c of [this.servers, this.sessions, this.agents]) c.close();
  }
}

async function main(argv) {
  let agent = null;
  const stop = (signal, number) => {
    process.stderr.write(`${PROG}: stopped by ${signal}; leaving the session\n`);
    const done = () => process.exit(128 + number);
    // A stopped agent ends within a second.
    (agent ? agent.leave(0.5) : Promise.resolve()).then(done, done);
  };
  process.once('SIGINT', () => stop('SIGINT', 2));
  process.once('SIGTERM', () => stop('SIGTERM', 15));
  try {
    const options = parseCommandLine(argv);
    if (options.help) {
      process.stdout.write(USAGE);
      return EXIT_OK;
    }
    agent = new Agent(options, loadProtocol(options.proto));
    await agent.run();
    return EXIT_OK;
  } catch (error) {
    if (!(error instanceof AgentError)) throw error;
    process.stderr.write(`${PROG}: ${error.message}\n`);
    if (agent) await agent.leave();
    return error.status;
  } finally {
    if (agent) agent.close();
  }
}

module.exports = { Rng, Policy, formatTenths, valenceTenths, STEP, TURN_LEFT, TURN_RIGHT };

if (require.main === module) {
  main(process.argv.slice(2)).then((code) => {
    process.exitCode = code;
  }, (error) => {
    process.stderr.write(`${PROG}: internal error: ${error && error.stack ? error.stack : error}\n`);
    process.exitCode = EXIT_RPC;
  });
}
