#!/usr/bin/python3
"""An enactive agent for Umwelt in Python: plays a session through a real
umwelt-server over gRPC, with a rule set that uses nothing but the results of
its own experiments.

The gRPC stubs are generated from proto/ at build time by the CMake target
`umwelt_python_stubs` into <build>/agents/python/gen; they are never
committed. Tell the agent where they are with --stubs DIR or the environment
variable UMWELT_PY_STUBS=DIR (default: build/agents/python/gen of this
checkout, the release preset's build tree). Run it with Debian's interpreter,
/usr/bin/python3, which has python3-grpcio and python3-protobuf.

    /usr/bin/python3 agents/python/umwelt_agent.py \\
        --stubs build/agents/python/gen --create --ticks 300 --seed 7
    /usr/bin/python3 agents/python/umwelt_agent.py --session s-0001-3fd4b1

Exit status: 0 when the episode ended (TRUNCATED or CLOSED), 1 when an RPC
failed or the server cannot be used, 2 for a usage error.

The policy and its random draws are specified in docs/agents.md ("The example
agents"); agents/node/umwelt-agent.js implements the same one, so with equal
seeds both make the same choices.
"""

import argparse
import os
import queue
import signal
import sys
import threading
import time

PROG = os.path.basename(sys.argv[0]) if sys.argv and sys.argv[0] else "umwelt_agent.py"
PROTOCOL = "umwelt.v1"
# The protocol revision this agent was written against.
PROTOCOL_REVISION = 1
EXIT_OK, EXIT_RPC, EXIT_USAGE = 0, 1, 2

# ExperimentType and EpisodeStatus numbers (umwelt/v1/world.proto); the
# policy and the RNG need no stubs, so that they can be tested without them.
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


def rpc_error(what, error):
    """AgentError naming the call, the gRPC status code and the server's
    sentence."""
    code = error.code().name if error.code() is not None else "UNKNOWN"
    return AgentError(f"{what} failed: {code}: {error.details()}")


class Stopped(Exception):
    """SIGINT or SIGTERM arrived."""


# --- The experiment stream -------------------------------------------------

_END = object()


class ExperimentStream:
    """One agent's experiments on AgentService.ExperimentStream: one request
    per experiment, each answered with one outcome. When the stream breaks
    (UNAVAILABLE) it opens a new one and sends the same experiment again,
    with the same (tick, seq): the server applies it at most once and answers
    it with the same Result."""

    def __init__(self, stub, pb, wait_s, reconnects, log):
        self._stub = stub
        self._pb = pb
        self._wait_s = wait_s
        self._max_reconnects = reconnects
        self._log = log
        self._call = None
        self._requests = None
        self._responses = None
        self.reconnects = 0

    def _open(self):
        requests = queue.Queue()
        responses = queue.Queue()
        # No deadline on the stream itself (it lasts the whole episode);
        # every answer has one instead (wait_s in send()).
        call = self._stub.ExperimentStream(iter(requests.get, _END))

        def read():
            try:
                for response in call:
                    responses.put(response)
                responses.put(_END)
            except Exception as error:  # pylint: disable=broad-except
                responses.put(error)

        threading.Thread(target=read, daemon=True).start()
        self._call, self._requests, self._responses = call, requests, responses

    def close(self):
        if self._call is not None:
            self._requests.put(_END)
            self._call.cancel()
            self._call = None

    def send(self, experiment):
        """The ExperimentOutcome of one experiment."""
        import grpc  # pylint: disable=import-outside-toplevel
        failures = 0
        while True:
            if self._call is None:
                self._open()
            self._requests.put(self._pb.ExperimentStreamRequest(experiments=[experiment]))
            try:
                item = self._responses.get(timeout=self._wait_s)
            except queue.Empty:
                self.close()
                raise AgentError(f"ExperimentStream failed: DEADLINE_EXCEEDED: no answer for "
                                 f"tick {experiment.tick} within {self._wait_s:g} s "
                                 f"(see --wait)") from None
            if isinstance(item, self._pb.ExperimentStreamResponse):
                if len(item.outcomes) != 1:
                    raise AgentError(f"ExperimentStream answered one experiment with "
                                     f"{len(item.outcomes)} outcomes")
                return item.outcomes[0]
            self.close()
            if item is _END:
                raise AgentError("ExperimentStream failed: the server ended the stream "
                                 f"before answering the experiment for tick {experiment.tick}")
            if not isinstance(item, grpc.RpcError):
                raise AgentError(f"ExperimentStream failed: {item!r}")
            if item.code() != grpc.StatusCode.UNAVAILABLE or failures >= self._max_reconnects:
                raise rpc_error("ExperimentStream", item)
            failures += 1
            self.reconnects += 1
            delay = min(0.1 * 2 ** failures, 2.0)
            self._log(f"stream lost ({item.code().name}: {item.details()}); re-sending tick "
                      f"{experiment.tick} seq {experiment.seq} in {delay:g} s "
                      f"(attempt {failures} of {self._max_reconnects})")
            time.sleep(delay)


# --- The run ---------------------------------------------------------------

def load_stubs(stubs_dir):
    """Imports grpc and the generated modules; AgentError (usage) naming what
    is missing."""
    try:
        import grpc  # pylint: disable=import-outside-toplevel
    except ImportError as error:
        raise AgentError(f"cannot import grpc ({error}); run with /usr/bin/python3 and install "
                         "python3-grpcio and python3-protobuf (deploy/install-deps.sh)",
                         EXIT_USAGE) from None
    marker = os.path.join(stubs_dir, "umwelt", "v1", "umwelt_pb2_grpc.py")
    if not os.path.isfile(marker):
        raise AgentError(f"no generated stubs in {stubs_dir} ({marker} is missing); build the "
                         "CMake target umwelt_python_stubs and pass its <build>/agents/python/gen "
                         "with --stubs DIR or UMWELT_PY_STUBS=DIR", EXIT_USAGE)
    sys.path.insert(0, os.path.abspath(stubs_dir))
    try:
        # pylint: disable=import-outside-toplevel
        from umwelt.v1 import session_pb2, umwelt_pb2, umwelt_pb2_grpc, world_pb2
    except ImportError as error:
        raise AgentError(f"cannot import the stubs in {stubs_dir}: {error}", EXIT_USAGE) from None
    return grpc, umwelt_pb2, umwelt_pb2_grpc, session_pb2, world_pb2


def default_stubs_dir():
    here = os.path.dirname(os.path.abspath(__file__))
    return os.path.normpath(os.path.join(here, "..", "..", "build", "agents", "python", "gen"))


def parse_args(argv):
    parser = argparse.ArgumentParser(
        prog=PROG,
        description="An enactive agent that plays an Umwelt session over gRPC (ExperimentStream) "
                    "using only the results of its experiments.",
        epilog="Exit status: 0 the episode ended (TRUNCATED or CLOSED); 1 an RPC failed or the "
               "server cannot be used; 2 usage error.")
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
                        help="the generated stubs (default: $UMWELT_PY_STUBS, else "
                             "build/agents/python/gen of this checkout)")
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


def make_channel(grpc, args):
    """A plaintext channel, or a TLS one when --tls-ca is given."""
    if not args.tls_ca:
        return grpc.insecure_channel(args.server)
    ca = read_file("--tls-ca", args.tls_ca, b"-----BEGIN CERTIFICATE-----")
    key = cert = None
    if args.tls_cert:
        cert = read_file("--tls-cert", args.tls_cert, b"-----BEGIN CERTIFICATE-----")
        key = read_file("--tls-key", args.tls_key, b"PRIVATE KEY-----")
    credentials = grpc.ssl_channel_credentials(
        root_certificates=ca, private_key=key, certificate_chain=cert)
    options = []
    if args.tls_server_name:
        options.append(("grpc.ssl_target_name_override", args.tls_server_name))
    return grpc.secure_channel(args.server, credentials, options=options)


def admin_metadata(args):
    """The call metadata of CreateSession: the admin token, if one is given."""
    if not args.admin_token_file:
        return ()
    token = read_file("--admin-token-file", args.admin_token_file, None).decode().strip()
    if not token:
        raise AgentError(f"--admin-token-file {args.admin_token_file}: the file holds no token",
                         EXIT_USAGE)
    return (("authorization", f"Bearer {token}"),)


class Agent:
    def __init__(self, args, modules):
        self.args = args
        self.grpc, self.pb, self.rpc, self.spb, self.wpb = modules
        self.channel = make_channel(self.grpc, args)
        self.servers = self.rpc.ServerServiceStub(self.channel)
        self.sessions = self.rpc.SessionServiceStub(self.channel)
        self.agents = self.rpc.AgentServiceStub(self.channel)
        self.join = None

    def log(self, text):
        print(f"{PROG}: {text}", file=sys.stderr, flush=True)

    def unary(self, name, method, request, metadata=()):
        try:
            return method(request, timeout=self.args.timeout, metadata=metadata)
        except self.grpc.RpcError as error:
            raise rpc_error(name, error) from None

    def check_server(self):
        info = self.unary("GetServerInfo", self.servers.GetServerInfo,
                          self.pb.GetServerInfoRequest())
        if info.protocol != PROTOCOL or info.protocol_revision < PROTOCOL_REVISION:
            raise AgentError(f"the server at {self.args.server} speaks {info.protocol!r} revision "
                             f"{info.protocol_revision}; this agent needs {PROTOCOL!r} revision "
                             f"{PROTOCOL_REVISION} or later")

    def session_info(self, session_id):
        return self.unary("GetSession", self.sessions.GetSession,
                          self.pb.GetSessionRequest(session_id=session_id)).session

    def run(self):
        args = self.args
        self.check_server()
        try:
            metrics = MetricsCsv(args.metrics_out) if args.metrics_out else None
        except OSError as error:
            raise AgentError(f"cannot write the metrics to {args.metrics_out}: "
                             f"{error.strerror}", EXIT_USAGE) from None
        if args.create:
            config = self.spb.SessionConfig(name=f"{args.name} (created by {PROG})")
            if args.ticks is not None:
                config.tick_limit = args.ticks
            created = self.unary("CreateSession", self.sessions.CreateSession,
                                 self.pb.CreateSessionRequest(config=config),
                                 metadata=admin_metadata(args))
            session_id = created.session.session_id
            print(f"session {session_id}", flush=True)
        else:
            session_id = args.session

        join = self.unary("Join", self.agents.Join, self.pb.JoinRequest(
            session_id=session_id, name=args.name,
            body=self.wpb.BodySpec(enactive=self.wpb.EnactiveBody())))
        self.join = join
        missing = [EXPERIMENT_NAMES[e] for e in EXPERIMENTS if e not in join.body.experiments]
        if missing:
            raise AgentError(f"the body offered by {session_id} lacks {', '.join(missing)}")
        print(f"joined {session_id} as {join.agent_id}: tick {join.next_tick} of "
              f"{join.tick_limit}, seed {args.seed}, alpha {args.alpha:g}", flush=True)
        if join.status == WAITING:
            self.log(f"{session_id} is WAITING for more agents to join; the first result "
                     "comes when they have")

        totals = Totals()
        policy = Policy(Rng(args.seed), args.alpha)
        stream = ExperimentStream(self.agents, self.pb, args.wait, args.reconnects, self.log)
        status = join.status
        tick, seq, missed = join.next_tick, 0, 0
        try:
            experiment = policy.decide() if status in (WAITING, RUNNING) else None
            while experiment is not None:
                seq += 1
                outcome = stream.send(self.pb.Experiment(
                    session_id=session_id, agent_id=join.agent_id, agent_token=join.agent_token,
                    tick=tick, seq=seq, experiment=experiment))
                if outcome.WhichOneof("outcome") == "error":
                    error = outcome.error
                    if error.code != self.grpc.StatusCode.FAILED_PRECONDITION.value[0]:
                        raise AgentError(f"Experiment for tick {tick} failed: "
                                         f"{_code_name(self.grpc, error.code)}: {error.message}")
                    # The session ended, or the tick resolved without us
                    # (lockstep deadline, realtime period): ask where it is.
                    info = self.session_info(session_id)
                    if info.status in (TRUNCATED, CLOSED):
                        status = info.status
                        break
                    if info.status == RUNNING and info.tick > tick:
                        missed += info.tick - tick
                        tick = info.tick
                        continue  # the same decision, for the open tick
                    raise AgentError(f"Experiment for tick {tick} failed: FAILED_PRECONDITION: "
                                     f"{error.message}")
                result = outcome.result
                tenths = valence_tenths(result.experiment, result.success)
                totals.results += 1
                totals.successes += int(result.success)
                totals.steps += int(result.experiment == STEP and result.success)
                totals.bumps += int(result.experiment == STEP and not result.success)
                totals.turns += int(result.experiment != STEP)
                totals.negatives += int(tenths < 0)
                totals.valence += tenths
                totals.last_seq = result.seq
                if metrics:
                    metrics.tick(result.tick, result.seq, result.experiment, result.success,
                                 tenths)
                policy.observe(result.experiment, result.success)
                status = result.status
                if status in (TRUNCATED, CLOSED):
                    break
                tick = result.tick + 1
                experiment = policy.decide()
        finally:
            stream.close()

        info = self.session_info(session_id)
        mine = next((a for a in info.agents if a.agent_id == join.agent_id), None)
        if mine is None:
            raise AgentError(f"GetSession of {session_id} does not list {join.agent_id}")
        score = mine.score
        if metrics:
            metrics.summary(totals, score.food, score.idles)
        print(f"summary: session={session_id} agent={join.agent_id} "
              f"status={STATUS_NAMES.get(status, status)} ticks={totals.results} "
              f"steps={totals.steps} bumps={totals.bumps} turns={totals.turns} "
              f"negative={totals.negatives} valence={format_tenths(totals.valence)} "
              f"food={score.food} idles={score.idles} missed={missed} "
              f"reconnects={stream.reconnects}", flush=True)

    def leave(self, timeout=3.0):
        """Best effort, after a failure or a signal: a body that is gone never
        makes a lockstep session wait for it again."""
        if self.join is None:
            return
        try:
            self.agents.Leave(self.pb.LeaveRequest(
                session_id=self.join.session_id, agent_id=self.join.agent_id,
                agent_token=self.join.agent_token), timeout=min(self.args.timeout, timeout))
        except self.grpc.RpcError:
            pass


def _code_name(grpc, number):
    for code in grpc.StatusCode:
        if code.value[0] == number:
            return code.name
    return f"code {number}"


def main(argv):
    args = parse_args(argv)

    def stop(signum, _frame):
        raise Stopped(signal.Signals(signum).name)

    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    agent = None
    try:
        stubs = args.stubs or os.environ.get("UMWELT_PY_STUBS") or default_stubs_dir()
        agent = Agent(args, load_stubs(stubs))
        agent.run()
        return EXIT_OK
    except AgentError as error:
        print(f"{PROG}: {error}", file=sys.stderr, flush=True)
        if agent:
            agent.leave()
        return error.status
    except Stopped as why:
        print(f"{PROG}: stopped by {why}; leaving the session", file=sys.stderr, flush=True)
        if agent:
            agent.leave(timeout=0.5)  # a stopped agent ends within a second
        return 128 + (signal.SIGTERM if str(why) == "SIGTERM" else signal.SIGINT)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
