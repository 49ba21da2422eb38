"""Umwelt for Python: a client of the umwelt.v1 maze server and Gymnasium and
PettingZoo environments over it (docs/python.md).

    import umwelt
    from umwelt.envs import UmweltEnv

    env = UmweltEnv()                       # the paper's maze, an embedded server
    obs, info = env.reset(seed=7)
    obs, reward, terminated, truncated, info = env.step(0)   # step
    env.close()

    with umwelt.Client("127.0.0.1:50051") as client:   # a server of one's own
        session = client.create_session(ticks=300).session
        agent = umwelt.Agent(client, session.session_id, "scoped", scope=4)
        result = agent.experiment("step")

The research setting is Hadfi's, *Investigating Enactive Learning for
Autonomous Intelligent Agents*.
"""

from umwelt.agent import (CLOSED, RUNNING, STEP, TRUNCATED, TURN_LEFT, TURN_RIGHT, WAITING, Agent,
                          AgentGroup, Seat, experiment_type, status_name)
from umwelt.client import PROTOCOL, PROTOCOL_REVISION, Client, read_token_file
from umwelt.config import body_spec, session_config
from umwelt.errors import (Cancelled, DeadlineExceeded, FailedPrecondition, InvalidArgument,
                           NotFound, PermissionDenied, ResourceExhausted, ServerExited,
                           SessionEnded, Unauthenticated, Unavailable, UmweltError)
from umwelt.server import EmbeddedServer, find_server_binary
from umwelt.streams import ExperimentStream, TickStream
from umwelt.world import WorldView

try:
    from umwelt._build_info import VERSION as __version__
except ImportError:  # pragma: no cover - a source checkout, not built
    __version__ = "0+unbuilt"

__all__ = [
    "Agent", "AgentGroup", "Client", "EmbeddedServer", "ExperimentStream", "Seat", "TickStream",
    "WorldView", "body_spec", "session_config", "experiment_type", "find_server_binary",
    "read_token_file", "status_name", "PROTOCOL", "PROTOCOL_REVISION", "STEP", "TURN_LEFT",
    "TURN_RIGHT", "WAITING", "RUNNING", "TRUNCATED", "CLOSED", "UmweltError", "InvalidArgument",
    "NotFound", "Unauthenticated", "PermissionDenied", "FailedPrecondition", "ResourceExhausted",
    "Unavailable", "DeadlineExceeded", "Cancelled", "SessionEnded", "ServerExited",
]


def __getattr__(name):
    # `import umwelt` alone gives umwelt.envs too, loaded when first used.
    if name == "envs":
        import importlib  # pylint: disable=import-outside-toplevel
        return importlib.import_module("umwelt.envs")
    raise AttributeError(f"module 'umwelt' has no attribute {name!r}")
