"""Unit tests of the Python agent's RNG and policy, without a server.

The RNG values are the golden values of tests/world/rng_test.cc (the
project's specified xoshiro256**, docs/determinism.md). The scripted policy
run is pinned identically in agents/node/test/policy.test.js, so the two
example agents cannot drift apart.

    cd agents/python/tests && /usr/bin/python3 -m unittest -v policy_test
"""

import os
import sys
import unittest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
import umwelt_agent as ua  # noqa: E402  pylint: disable=wrong-import-position

# The first decisions of Policy(Rng(123), alpha 0.25) in a scripted world
# where every fourth step bumps: S step ok, B bump, L/R turn left/right.
SCRIPTED_123 = "RSLSSBLSSSBSSSBLSSSBLSSSBSSSLBSLSSBLSSSBLSRSLSBR"


def scripted_run(policy, decisions):
    out, steps = [], 0
    for _ in range(decisions):
        experiment = policy.decide()
        success = True
        if experiment == ua.STEP:
            success = steps % 4 != 3
            steps += 1
        policy.observe(experiment, success)
        out.append({ua.TURN_LEFT: "L", ua.TURN_RIGHT: "R"}.get(experiment, "S" if success else "B"))
    return "".join(out)


class RngTest(unittest.TestCase):
    def test_seeding_and_next_golden(self):
        cases = {
            0: ([0xE220A8397B1DCDAF, 0x6E789E6AA1B965F4, 0x06C45D188009454F, 0xF88BB8A8724C81EC],
                [0x99EC5F36CB75F2B4, 0xBF6E1F784956452A, 0x1A5F849D4933E6E0]),
            42: ([0xBDD732262FEB6E95, 0x28EFE333B266F103, 0x47526757130F9F52, 0x581CE1FF0E4AE394],
                 [0x15780B2E0C2EC716, 0x6104D9866D113A7E, 0xAE17533239E499A1]),
            0xDEADBEEF: ([0x4ADFB90F68C9EB9B, 0xDE586A3141A10922, 0x021FBC2F8E1CFC1D,
                          0x7466CE737BE16790],
                         [0xC5555444A74D7E83, 0x65C30D37B4B16E38, 0x54F773200A4EFA23]),
        }
        for seed, (state, nexts) in cases.items():
            rng = ua.Rng(seed)
            self.assertEqual(rng.s, state, f"seed {seed}")
            self.assertEqual([rng.next() for _ in nexts], nexts, f"seed {seed}")

    def test_reference_state(self):
        rng = ua.Rng(state=[1, 2, 3, 4])
        self.assertEqual([rng.next() for _ in range(3)], [11520, 0, 1509978240])

    def test_uniform_golden_and_draw_count(self):
        rng = ua.Rng(7)
        cases = [(1, 0), (2, 0), (3, 2), (6, 5), (10, 9), (100, 0x57),
                 (0x100000001, 0xF8D72C2), (0xC000000000000000, 0x1D2610B8012A810A),
                 (0xFFFFFFFFFFFFFFFF, 0x8A971122D61F6196), (3, 2), (0x3B9ACA07, 0x37F77A65)]
        self.assertEqual([rng.uniform(n) for n, _ in cases], [v for _, v in cases])
        self.assertEqual(rng.s, [0x6BCCEC5AD1D76F61, 0xD94899932D7241FA, 0x23924622087E21C5,
                                 0xB98DA1077AB095E4])

    def test_uniform_rejects_and_redraws(self):
        rng = ua.Rng(0)
        self.assertEqual(rng.uniform(0xC000000000000000), 0x8F92979A3700B3DF)
        two = ua.Rng(0)
        two.next()
        two.next()
        self.assertEqual(rng.s, two.s)

    def test_uniform_real_golden(self):
        rng = ua.Rng(42)
        expected = ["0x1.5780b2e0c2ec0p-4", "0x1.84136619b444ep-2", "0x1.5c2ea66473c93p-1",
                    "0x1.d9715a8e0766cp-1"]
        self.assertEqual([rng.uniform_real() for _ in expected],
                         [float.fromhex(x) for x in expected])


class PolicyTest(unittest.TestCase):
    def test_scripted_run_is_pinned(self):
        self.assertEqual(scripted_run(ua.Policy(ua.Rng(123), 0.25), len(SCRIPTED_123)),
                         SCRIPTED_123)

    def test_rules_without_exploration(self):
        for seed in range(50):
            p = ua.Policy(ua.Rng(seed), 0.0)
            self.assertEqual(p.decide(), ua.STEP, "the first decision is a step")
            p.observe(ua.STEP, True)
            self.assertEqual(p.decide(), ua.STEP, "keep stepping while steps succeed")
            p.observe(ua.STEP, False)
            turn = p.decide()
            self.assertIn(turn, (ua.TURN_LEFT, ua.TURN_RIGHT), "a bump is followed by a turn")
            p.observe(turn, True)
            self.assertEqual(p.decide(), ua.STEP, "a turn is followed by a step")
            p.observe(ua.STEP, False)
            self.assertEqual(p.decide(), turn, "a bump after a turn: the same turn again")

    def test_prefers_the_side_that_worked(self):
        chosen = 0
        trials = 2000
        rng = ua.Rng(99)
        for _ in range(trials):
            p = ua.Policy(rng, 0.0)
            p.observe(ua.STEP, False)
            p.observe(ua.TURN_RIGHT, True)
            p.observe(ua.STEP, True)  # the right turn opened a way
            p.observe(ua.STEP, False)
            chosen += p.decide() == ua.TURN_RIGHT
        self.assertGreater(chosen / trials, 0.70)
        self.assertLess(chosen / trials, 0.80)

    def test_alpha_one_explores_uniformly(self):
        p = ua.Policy(ua.Rng(5), 1.0)
        counts = {e: 0 for e in ua.EXPERIMENTS}
        for _ in range(3000):
            counts[p.decide()] += 1
            p.observe(ua.STEP, True)
        for e, n in counts.items():
            self.assertGreater(n, 850, ua.EXPERIMENT_NAMES[e])
            self.assertLess(n, 1150, ua.EXPERIMENT_NAMES[e])

    def test_valences_and_their_text(self):
        self.assertEqual(ua.valence_tenths(ua.STEP, True), 100)
        self.assertEqual(ua.valence_tenths(ua.STEP, False), -10)
        self.assertEqual(ua.valence_tenths(ua.TURN_LEFT, True), -3)
        self.assertEqual(ua.valence_tenths(ua.TURN_RIGHT, True), -3)
        self.assertEqual([ua.format_tenths(t) for t in (100, -10, -3, 52103, 0, -7, 5)],
                         ["10", "-1", "-0.3", "5210.3", "0", "-0.7", "0.5"])


if __name__ == "__main__":
    unittest.main()
