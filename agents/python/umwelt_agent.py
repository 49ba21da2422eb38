#!/usr/bin/python3
"""An enactive agent for Umwelt in Python: plays a session through a real
umwelt-server over gRPC, with a rule set that uses nothing but the results of
its own experiments.

A short program on the Python package `umwelt` (client/python,
docs/python.md): umwelt.Client calls the server, umwelt.Agent joins and
plays with exactly-once (tick, seq) and resumption after a lost connection.
Where the package is: --stubs DIR or UMWELT_PY_STUBS=DIR, a directory that
holds it (the build tree's copy, <build>/client/python/lib, made by the
CMake target umwelt_python_stubs; default: that of this checkout's release
build), else the package installed in the running Python. Run it with
Debian's interpreter, /usr/bin/python3, which has python3-grpcio and
python3-protobuf.

    /usr/bin/python3 agents/python/umwelt_agent.py \\
        --stubs build/client/python/lib --create --ticks 300 --seed 7
    /usr/bin/python3 agents/python/umwelt_agent.py --session s-0001-3fd4b1

Exit status: 0 when the episode ended (TRUNCATED or CLOSED), 1 when an RPC
failed or the server cannot be used, 2 for a usage error, 128 + the signal
after SIGINT or SIGTERM.

The policy and its random draws are specified in docs/agents.md ("The example
agents"); agents/node/umwelt-agent.js implements the same one, so with equal
seeds both make the same choices.
"""

import argparse
import logging
import os
import signal
import sys

PROG = os.path.basename(sys.argv[0]) if sys.argv and sys.argv[0] else "umwelt_agent.py"
EXIT_OK, EXIT_RPC, EXIT_USAGE = 0, 1, 2

# ExperimentType and EpisodeStatus numbers (umwelt/v1/world.proto); the
# policy and the RNG need no package, so that they can be tested without it.
STEP, TURN_LEFT, TURN_RIGHT = 1, 2, 3
EXPERIMENTS = (STEP, TURN_LEFT, TURN_RIGHT)
EXPERIMENT_NAMES = {STEP: "step", TURN_LEFT: "turn_left", TURN_RIGHT: "turn_right"}
WAITING, RUNNING, TRUNCATED, CLOSED = 1, 2, 3, 4
STATUS_NAMES = {0: "UNSPECIFIED", WAITING: "WAITING", RUNNING: "RUNNING",
                TRUNCATED: "TRUNCATED", CLOSED: "CLOSED"}

# Valences of the primitive interactions, in tenths (the paper's defaults:
# step ok +10, step fails -1, either turn -0.3); integers keep sums exact.
def valence_tenths(experiment, success):
    if experiment == STEP:
        return 100 if success else -10
    return -3


def format_tenths(tenths):
    """10 for 100, -0.3 for -3, 5210.3 for 52103: no float rounding."""
    sign = "-" if tenths < 0 else ""
    whole, frac = divmod(abs(tenths), 10)
    return f"{sign}{whole}.{frac}" if frac else f"{sign}{whole}"


# --- The project's RNG (docs/determinism.md), with Python's big integers ---

M64 = (1 << 64) - 1


def _splitmix64(state):
    state = (state + 0x9E3779B97F4A7C15) & M64
    z = state
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & M64
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & M64
    return state, z ^ (z >> 31)


def _rotl(x, k):
    return ((x << k) | (x >> (64 - k))) & M64


class Rng:
    """xoshiro256** seeded through SplitMix64, with the Uniform(n) and
    Bernoulli(p) distributions of docs/determinism.md."""

    def __init__(self, seed=0, state=None):
        if state is not None:
            self.s = list(state)
            return
        t = seed & M64
        self.s = []
        for _ in range(4):
            t, out = _splitmix64(t)
            self.s.append(out)

    def next(self):
        s = self.s
        result = (_rotl((s[1] * 5) & M64, 7) * 9) & M64
        t = (s[1] << 17) & M64
        s[2] ^= s[0]
        s[3] ^= s[1]
        s[1] ^= s[2]
        s[0] ^= s[3]
        s[2] ^= t
        s[3] = _rotl(s[3], 45)
        return result

    def uniform(self, n):
        """An integer in [0, n) without bias (Lemire's multiply-shift)."""
        if n == 0:
            return 0
        m = self.next() * n
        low = m & M64
        if low < n:
            threshold = ((1 << 64) - n) % n
            while low < threshold:
                m = self.next() * n
                low = m & M64
        return m >> 64

    def uniform_real(self):
        return (self.next() >> 11) * (1.0 / (1 << 53))

    def bernoulli(self, p):
        return self.uniform_real() < p


class Policy:
    """Enactive rules over the results of the agent's own experiments.

    Each decision draws Bernoulli(alpha); when it holds, the experiment is
    EXPERIMENTS[Uniform(3)] (exploration). Otherwise:
      * first decision, after a successful step, or after a turn: step;
      * after a bump (failed step) that followed a turn: the same turn again
        (that side did not open a way; turning back would face the wall);
      * after another bump: turn to the preferred side -- the side whose turn
        was last followed by a successful step -- when Bernoulli(0.75) holds,
        else to the other side; with no preferred side yet, left or right by
        Uniform(2) (0 = left).
    """

    PREFER = 0.75

    def __init__(self, rng, alpha):
        self.rng = rng
        self.alpha = alpha
        self.last = None          # (experiment, success) of the last result
        self.before_last = None   # the experiment of the result before it
        self.preferred = None     # TURN_LEFT, TURN_RIGHT or None

    def decide(self):
        if self.rng.bernoulli(self.alpha):
            return EXPERIMENTS[self.rng.uniform(len(EXPERIMENTS))]
        if self.last is None or self.last != (STEP, False):
            return STEP
        if self.before_last in (TURN_LEFT, TURN_RIGHT):
            return self.before_last
        if self.preferred is None:
            return (TURN_LEFT, TURN_RIGHT)[self.rng.uniform(2)]
        if self.rng.bernoulli(self.PREFER):
            return self.preferred
        return TURN_RIGHT if self.preferred == TURN_LEFT else TURN_LEFT

    def observe(self, experiment, success):
        previous = self.last[0] if self.last else None
        if experiment == STEP and success and previous in (TURN_LEFT, TURN_RIGHT):
            self.preferred = previous
        self.before_last = previous
        self.last = (experiment, success)


# --- Metrics ---------------------------------------------------------------

class Totals:
    def __init__(self):
        self.results = 0
        self.successes = 0
        self.steps = 0
        self.bumps = 0
        self.turns = 0
        self.negatives = 0
        self.valence = 0  # tenths
        self.last_seq = 0


class MetricsCsv:
    """The metrics CSV (--metrics-out): a header, one row per result (kind
    "tick") in tick order, then one "summary" row. The columns are a subset
    of the C++ harness's (agents/harness/metrics.h), with the same meaning:
      kind,tick,seq,experiment,success,valence,negative,bump,step,food,idle
    food is empty on tick rows (an enactive body is not told); on the
    summary row tick is the number of tick rows, seq the last one, success,
    negative, bump and step are counts, valence the sum, and food and idle
    the server's counts (GetSession -> AgentInfo.score)."""

    HEADER = "kind,tick,seq,experiment,success,valence,negative,bump,step,food,idle\n"

    def __init__(self, path):
        self.path = path
        self.out = open(path, "w", encoding="utf-8")  # pylint: disable=consider-using-with
        self.out.write(self.HEADER)

    def tick(self, tick, seq, experiment, success, tenths):
        bump = int(experiment == STEP and not success)
        step = int(experiment == STEP and success)
        self.out.write(f"tick,{tick},{seq},{EXPERIMENT_NAMES[experiment]},{int(success)},"
                       f"{format_tenths(tenths)},{int(tenths < 0)},{bump},{step},,0\n")

    def summary(self, totals, food, idles):
        self.out.write(f"summary,{totals.results},{totals.last_seq},,{totals.successes},"
                       f"{format_tenths(totals.valence)},{totals.negatives},{totals.bumps},"
                       f"{totals.steps},{food},{idles}\n")
        self.out.close()


# --- Errors ----------------------------------------------------------------

class AgentError(Exception):
    """Ends the run with an exit status and a sentence for people."""

    def __init__(self, message, status=EXIT_RPC):
        super().__init__(message)
        self.status = status


class Stopped(BaseException):
    """SIGINT or SIGTERM arrived. A BaseException, as KeyboardInterrupt is, so
    that no `except Exception` on its way (gRPC's, logging's) swallows it."""


# --- The package -------------------------------------------------------------

def default_package_dir():
    here = os.path.dirname(os.path.abspath(__file__))
    return os.path.normpath(os.path.join(here, "..", "..", "build", "client", "python", "lib"))


def load_umwelt(package_dir, given):
    """Imports the umwelt package from `package_dir` (or, when that was not
    given and holds none, the installed one); AgentError (usage) naming what
    is missing."""
    marker = os.path.join(package_dir, "umwelt", "v1", "umwelt_pb2_grpc.py")
    if os.path.isfile(marker):
        sys.path.insert(0, os.path.abspath(package_dir))
    elif given:
        raise AgentError(f"no umwelt package with its stubs in {package_dir} ({marker} is "
                         "missing); build the CMake target umwelt_python_stubs and pass its "
                         "<build>/client/python/lib with --stubs DIR or UMWELT_PY_STUBS=DIR, or "
                         "install the package (pip install --no-build-isolation ./client/python)",
                         EXIT_USAGE)
    try:
        import umwelt  # pylint: disable=import-outside-toplevel
    except ImportError as error:
        raise AgentError(f"cannot import the umwelt package ({error}); pass --stubs DIR (see "
                         "--help), run with /usr/bin/python3 and install python3-grpcio and "
                         "python3-protobuf (deploy/install-deps.sh)", EXIT_USAGE) from None
    return umwelt


# --- The command line --------------------------------------------------------

def parse_args(argv):
    parser = argparse.ArgumentParser(
        prog=PROG,
        description="An enactive agent that plays an Umwelt session over gRPC (ExperimentStream) "
                    "using only the results of its experiments.",
        epilog="Exit status: 0 the episode ended (TRUNCATED or CLOSED); 1 an RPC failed or the "
               "server cannot be used; 2 usage error; 130 or 143 after SIGINT or SIGTERM.")
    parser.add_argument("--server", default="127.0.0.1:50051", metavar="HOST:PORT",
                        help="the server (default %(default)s)")
    which = parser.add_mutually_exclusive_group(required=True)
    which.add_argument("--session", metavar="ID", help="join this session")
    which.add_argument("--create", action="store_true",
                       help="create a session (the paper's defaults, --ticks) and join it")
    parser.add_argument("--ticks", type=int, metavar="N",
                        help="with --create: the tick limit (default: the server's, 1000)")
    parser.add_argument("--seed", type=int, default=1, metavar="N",
                        help="the agent's RNG seed, 0 ... 2^64-1 (default %(default)s)")
    parser.add_argument("--alpha", type=float, default=0.1, metavar="A",
                        help="probability of a random experiment, 0 ... 1 (default %(default)s)")
    parser.add_argument("--name", default="python enactive rules", metavar="TEXT",
                        help="a label for people, shown by the server (default '%(default)s')")
    parser.add_argument("--metrics-out", metavar="FILE", help="write the metrics CSV here")
    parser.add_argument("--stubs", metavar="DIR",
                        help="the directory holding the umwelt package (default: "
                             "$UMWELT_PY_STUBS, else build/client/python/lib of this checkout, "
                             "else the installed package)")
    parser.add_argument("--timeout", type=float, default=10.0, metavar="S",
                        help="deadline of each unary call, seconds (default %(default)s)")
    parser.add_argument("--wait", type=float, default=120.0, metavar="S",
                        help="longest wait for one result, seconds, including the wait for "
                             "other agents to join (default %(default)s)")
    parser.add_argument("--reconnects", type=int, default=5, metavar="N",
                        help="times in a row a broken stream is re-opened (default %(default)s)")
    parser.add_argument("--tls-ca", metavar="FILE",
                        help="connect with TLS; the server's certificate must be signed by a "
                             "CA in this PEM file")
    parser.add_argument("--tls-cert", metavar="FILE",
                        help="PEM client certificate, for servers that require one (mutual TLS)")
    parser.add_argument("--tls-key", metavar="FILE", help="PEM private key of --tls-cert")
    parser.add_argument("--tls-server-name", metavar="NAME",
                        help="the name to check in the server's certificate instead of the "
                             "host of --server")
    parser.add_argument("--admin-token-file", metavar="FILE",
                        help="file holding the server's admin token (for --create)")
    args = parser.parse_args(argv)
    if (args.tls_cert is None) != (args.tls_key is None):
        parser.error("--tls-cert and --tls-key go together")
    if (args.tls_cert or args.tls_server_name) and not args.tls_ca:
        parser.error("--tls-cert, --tls-key and --tls-server-name need --tls-ca")
    if args.ticks is not None and not args.create:
        parser.error("--ticks needs --create")
    if args.ticks is not None and args.ticks < 1:
        parser.error("--ticks must be at least 1")
    if not 0 <= args.seed <= M64:
        parser.error("--seed must be in 0 ... 2^64-1")
    if not 0.0 <= args.alpha <= 1.0:
        parser.error("--alpha must be in 0 ... 1")
    if not args.timeout > 0 or not args.wait > 0:
        parser.error("--timeout and --wait must be positive")
    if args.reconnects < 0:
        parser.error("--reconnects must be at least 0")
    return args


def read_file(flag, path, what):
    """The bytes of a file a flag names; a usage error naming both otherwise."""
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError as error:
        raise AgentError(f"{flag} {path}: {error.strerror}", EXIT_USAGE) from None
    if what and what not in data:
        raise AgentError(f"{flag} {path}: holds no PEM {what.decode()}", EXIT_USAGE)
    return data


def connect(umwelt, args):
    """The umwelt.Client of the flags (plaintext, or TLS with --tls-ca);
    it checks the server's protocol at once."""
    tls = {}
    if args.tls_ca:
        tls["tls_ca"] = read_file("--tls-ca", args.tls_ca, b"-----BEGIN CERTIFICATE-----")
        if args.tls_cert:
            tls["tls_cert"] = read_file("--tls-cert", args.tls_cert, b"-----BEGIN CERTIFICATE-----")
            tls["tls_key"] = read_file("--tls-key", args.tls_key, b"PRIVATE KEY-----")
        tls["tls_server_name"] = args.tls_server_name
    token = None
    if args.admin_token_file:
        token = read_file("--admin-token-file", args.admin_token_file, None).decode().strip()
        if not token:
            raise AgentError(f"--admin-token-file {args.admin_token_file}: the file holds no "
                             "token", EXIT_USAGE)
    try:
        return umwelt.Client(args.server, admin_token=token, timeout=args.timeout, **tls)
    except ValueError as error:
        raise AgentError(f"--server {args.server}: {error}", EXIT_USAGE) from None


# --- The run -----------------------------------------------------------------

class Run:
    """One episode of the policy in one session, through the umwelt package."""

    def __init__(self, umwelt, args):
        self.umwelt = umwelt
        self.args = args
        self.client = None
        self.agent = None

    def start(self):
        """Connects, opens the metrics file, makes the session (--create) and
        joins it; the session id."""
        args = self.args
        self.client = connect(self.umwelt, args)
        try:
            self.metrics = MetricsCsv(args.metrics_out) if args.metrics_out else None
        except OSError as error:
            raise AgentError(f"cannot write the metrics to {args.metrics_out}: "
                             f"{error.strerror}", EXIT_USAGE) from None
        session_id = args.session
        if args.create:
            created = self.client.create_session(
                name=f"{args.name} (created by {PROG})"[:200], ticks=args.ticks)
            session_id = created.session.session_id
            print(f"session {session_id}", flush=True)
        # One experiment per ExperimentStream request, as the Node agent sends.
        self.agent = self.umwelt.Agent(self.client, session_id, "enactive", name=args.name,
                                       wait=args.wait, reconnects=args.reconnects,
                                       transport="stream")
        join = self.agent.join_response
        missing = [EXPERIMENT_NAMES[e] for e in EXPERIMENTS if e not in join.body.experiments]
        if missing:
            raise AgentError(f"the body offered by {session_id} lacks {', '.join(missing)}")
        print(f"joined {session_id} as {join.agent_id}: tick {join.next_tick} of "
              f"{join.tick_limit}, seed {args.seed}, alpha {args.alpha:g}", flush=True)
        if join.status == WAITING:
            log(f"{session_id} is WAITING for more agents to join; the first result comes "
                "when they have")
        return session_id

    def play(self, totals):
        """The policy's experiments until the episode ends; the final status."""
        policy = Policy(Rng(self.args.seed), self.args.alpha)
        status = self.agent.status
        if status not in (WAITING, RUNNING):
            return status
        while True:
            try:
                result = self.agent.experiment(policy.decide())
            except self.umwelt.SessionEnded as ended:
                return {"TRUNCATED": TRUNCATED, "CLOSED": CLOSED}[ended.status]
            tenths = valence_tenths(result.experiment, result.success)
            totals.results += 1
            totals.successes += int(result.success)
            totals.steps += int(result.experiment == STEP and result.success)
            totals.bumps += int(result.experiment == STEP and not result.success)
            totals.turns += int(result.experiment != STEP)
            totals.negatives += int(tenths < 0)
            totals.valence += tenths
            totals.last_seq = result.seq
            if self.metrics:
                self.metrics.tick(result.tick, result.seq, result.experiment, result.success,
                                  tenths)
            policy.observe(result.experiment, result.success)
            if result.status in (TRUNCATED, CLOSED):
                return result.status

    def finish(self, session_id, status, totals):
        """The metrics' summary row and the summary line, with the server's
        food and idles (GetSession)."""
        info = self.client.get_session(session_id)
        agent_id = self.agent.agent_id
        mine = next((a for a in info.agents if a.agent_id == agent_id), None)
        if mine is None:
            raise AgentError(f"GetSession of {session_id} does not list {agent_id}")
        score = mine.score
        if self.metrics:
            self.metrics.summary(totals, score.food, score.idles)
        print(f"summary: session={session_id} agent={agent_id} "
              f"status={STATUS_NAMES.get(status, status)} ticks={totals.results} "
              f"steps={totals.steps} bumps={totals.bumps} turns={totals.turns} "
              f"negative={totals.negatives} valence={format_tenths(totals.valence)} "
              f"food={score.food} idles={score.idles} missed={self.agent.missed} "
              f"reconnects={self.agent.reconnects}", flush=True)

    def run(self):
        session_id = self.start()
        totals = Totals()
        status = self.play(totals)
        self.finish(session_id, status, totals)

    def leave(self, timeout=3.0):
        """Best effort, after a failure or a signal: a body that is gone never
        makes a lockstep session wait for it again."""
        if self.agent is not None:
            try:
                self.agent.leave(timeout=min(self.args.timeout, timeout))
            except self.umwelt.UmweltError:
                pass

    def close(self):
        if self.client is not None:
            self.client.close()


def log(text):
    print(f"{PROG}: {text}", file=sys.stderr, flush=True)


def main(argv):
    args = parse_args(argv)

    stopping = []

    def stop(signum, _frame):
        # Once: a repeat while leaving (`timeout` and other supervisors
        # signal the child and then its process group) changes nothing.
        if stopping:
            return
        stopping.append(signum)
        raise Stopped(signal.Signals(signum).name)

    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    # The package's notices (a lost stream, each reconnection) on stderr.
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter(f"{PROG}: %(message)s"))
    logging.getLogger("umwelt").addHandler(handler)
    run = None
    try:
        given = args.stubs or os.environ.get("UMWELT_PY_STUBS")
        umwelt = load_umwelt(given or default_package_dir(), bool(given))
        run = Run(umwelt, args)
        try:
            run.run()
        except umwelt.UmweltError as error:
            raise AgentError(str(error)) from None
        return EXIT_OK
    except AgentError as error:
        log(str(error))
        if run:
            run.leave()
        return error.status
    except Stopped as why:
        log(f"stopped by {why}; leaving the session")
        if run:
            run.leave(timeout=0.5)  # a stopped agent ends within a second
        return 128 + (signal.SIGTERM if str(why) == "SIGTERM" else signal.SIGINT)
    finally:
        if run:
            run.close()


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
