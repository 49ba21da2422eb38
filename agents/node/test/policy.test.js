// Unit tests of the Node agent's RNG and policy, without a server.
//
// The RNG values are the golden values of tests/world/rng_test.cc (the
// project's specified xoshiro256**, docs/determinism.md). The scripted policy
// run is pinned identically in agents/python/tests/policy_test.py, so the two
// example agents cannot drift apart.
//
//   node --test agents/node/test/
'use strict';

const test = require('node:test');
const assert = require('node:assert/strict');
const { Rng, Policy, formatTenths, valenceTenths, STEP, TURN_LEFT, TURN_RIGHT } =
  require('../umwelt-agent.js');

// The first decisions of Policy(Rng(123), alpha 0.25) in a scripted world
// where every fourth step bumps: S step ok, B bump, L/R turn left/right.
const SCRIPTED_123 = 'RSLSSBLSSSBSSSBLSSSBLSSSBSSSLBSLSSBLSSSBLSRSLSBR';

function scriptedRun(policy, decisions) {
  let out = '';
  let steps = 0;
  for (let i = 0; i < decisions; i++) {
    const experiment = policy.decide();
    let success = true;
    if (experiment === STEP) {
      success = steps % 4 !== 3;
      steps += 1;
    }
    policy.observe(experiment, success);
    out += experiment === TURN_LEFT ? 'L' : experiment === TURN_RIGHT ? 'R' : success ? 'S' : 'B';
  }
  return out;
}

// 0x1.<mantissa>p<exponent> as a Number, exactly.
const hexFloat = (mantissa, exponent) =>
  Number(BigInt(`0x1${mantissa}`)) * 2 ** (exponent - 4 * mantissa.length);

test('seeding and next() match the golden values', () => {
  const cases = [
    [0n, [0xe220a8397b1dcdafn, 0x6e789e6aa1b965f4n, 0x06c45d188009454fn, 0xf88bb8a8724c81ecn],
      [0x99ec5f36cb75f2b4n, 0xbf6e1f784956452an, 0x1a5f849d4933e6e0n]],
    [42n, [0xbdd732262feb6e95n, 0x28efe333b266f103n, 0x47526757130f9f52n, 0x581ce1ff0e4ae394n],
      [0x15780b2e0c2ec716n, 0x6104d9866d113a7en, 0xae17533239e499a1n]],
    [0xdeadbeefn, [0x4adfb90f68c9eb9bn, 0xde586a3141a10922n, 0x021fbc2f8e1cfc1dn, 0x7466ce737be16790n],
      [0xc5555444a74d7e83n, 0x65c30d37b4b16e38n, 0x54f773200a4efa23n]],
  ];
  for (const [seed, state, nexts] of cases) {
    const rng = new Rng(seed);
    assert.deepEqual(rng.s, state, `seed ${seed}`);
    assert.deepEqual(nexts.map(() => rng.next()), nexts, `seed ${seed}`);
  }
});

test('the reference state {1, 2, 3, 4}', () => {
  const rng = new Rng(0n, [1n, 2n, 3n, 4n]);
  assert.deepEqual([rng.next(), rng.next(), rng.next()], [11520n, 0n, 1509978240n]);
});

test('uniform() matches the golden values and draw count', () => {
  const rng = new Rng(7n);
  const cases = [[1n, 0n], [2n, 0n], [3n, 2n], [6n, 5n], [10n, 9n], [100n, 0x57n],
    [0x100000001n, 0xf8d72c2n], [0xc000000000000000n, 0x1d2610b8012a810an],
    [0xffffffffffffffffn, 0x8a971122d61f6196n], [3n, 2n], [0x3b9aca07n, 0x37f77a65n]];
  assert.deepEqual(cases.map(([n]) => rng.uniform(n)), cases.map(([, v]) => v));
  assert.deepEqual(rng.s, [0x6bccec5ad1d76f61n, 0xd94899932d7241fan, 0x23924622087e21c5n, 0xb98da1077ab095e4n]);
  assert.equal(typeof new Rng(7n).uniform(3), 'number', 'a Number n gives a Number');
});

test('uniform() rejects and redraws', () => {
  const rng = new Rng(0n);
  assert.equal(rng.uniform(0xc000000000000000n), 0x8f92979a3700b3dfn);
  const two = new Rng(0n);
  two.next();
  two.next();
  assert.deepEqual(rng.s, two.s);
});

test('uniformReal() matches the golden values', () => {
  const rng = new Rng(42n);
  const expected = [hexFloat('5780b2e0c2ec0', -4), hexFloat('84136619b444e', -2),
    hexFloat('5c2ea66473c93', -1), hexFloat('d9715a8e0766c', -1)];
  assert.deepEqual(expected.map(() => rng.uniformReal()), expected);
});

test('the scripted run is pinned (the same as the Python agent)', () => {
  assert.equal(scriptedRun(new Policy(new Rng(123n), 0.25), SCRIPTED_123.length), SCRIPTED_123);
});

test('rules without exploration', () => {
  for (let seed = 0n; seed < 50n; seed++) {
    const p = new Policy(new Rng(seed), 0);
    assert.equal(p.decide(), STEP, 'the first decision is a step');
    p.observe(STEP, true);
    assert.equal(p.decide(), STEP, 'keep stepping while steps succeed');
    p.observe(STEP, false);
    const turn = p.decide();
    assert.ok(turn === TURN_LEFT || turn === TURN_RIGHT, 'a bump is followed by a turn');
    p.observe(turn, true);
    assert.equal(p.decide(), STEP, 'a turn is followed by a step');
    p.observe(STEP, false);
    assert.equal(p.decide(), turn, 'a bump after a turn: the same turn again');
  }
});

test('prefers the side that worked', () => {
  const rng = new Rng(99n);
  const trials = 2000;
  let chosen = 0;
  for (let i = 0; i < trials; i++) {
    const p = new Policy(rng, 0);
    p.observe(STEP, false);
    p.observe(TURN_RIGHT, true);
    p.observe(STEP, true); // the right turn opened a way
    p.observe(STEP, false);
    if (p.decide() === TURN_RIGHT) chosen += 1;
  }
  assert.ok(chosen / trials > 0.7 && chosen / trials < 0.8, `${chosen} of ${trials}`);
});

test('valences and their text', () => {
  assert.equal(valenceTenths(STEP, true), 100);
  assert.equal(valenceTenths(STEP, false), -10);
  assert.equal(valenceTenths(TURN_LEFT, true), -3);
  assert.equal(valenceTenths(TURN_RIGHT, true), -3);
  assert.deepEqual([100, -10, -3, 52103, 0, -7, 5].map(formatTenths),
    ['10', '-1', '-0.3', '5210.3', '0', '-0.7', '0.5']);
});
