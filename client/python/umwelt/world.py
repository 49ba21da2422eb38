"""A session's world as its tick stream tells it, and its text rendering.

    view = umwelt.WorldView()
    for message in client.stream_ticks(session_id):
        view.apply(message)
        print(view.render(tick_limit=300))

render() draws the frame `umwelt watch` draws (client/render.cc): a status
line, the maze inside a border of '#', '.' free, '*' food, the first body
as '^' '>' 'v' '<' by its heading and the n-th (n >= 2) as n in base 36,
one line per body, and the legend.
"""

from __future__ import annotations

from umwelt._proto import world_pb2
from umwelt.agent import status_name

__all__ = ["WorldView", "Body", "HEADING_LETTERS"]

_ARROWS = {world_pb2.HEADING_NORTH: "^", world_pb2.HEADING_EAST: ">",
           world_pb2.HEADING_SOUTH: "v", world_pb2.HEADING_WEST: "<"}
HEADING_LETTERS = {world_pb2.HEADING_NORTH: "N", world_pb2.HEADING_EAST: "E",
                   world_pb2.HEADING_SOUTH: "S", world_pb2.HEADING_WEST: "W"}
_DIGITS = "0123456789abcdefghijklmnopqrstuvwxyz"
_EXPERIMENTS = {world_pb2.EXPERIMENT_TYPE_STEP: "step",
                world_pb2.EXPERIMENT_TYPE_TURN_LEFT: "turn_left",
                world_pb2.EXPERIMENT_TYPE_TURN_RIGHT: "turn_right"}


class Body:
    """A body as the view knows it: where it is, its score, its last event."""

    __slots__ = ("agent_id", "x", "y", "heading", "score", "active", "scoped", "event")

    def __init__(self, agent_id: str):
        self.agent_id = agent_id
        self.x = self.y = 0
        self.heading = world_pb2.HEADING_UNSPECIFIED
        self.score = world_pb2.AgentScore(agent_id=agent_id)
        self.active = True
        self.scoped = False
        self.event = None  # the AgentEvent of the last tick


def _symbol(index: int, heading: int) -> str:
    if index == 0:
        return _ARROWS.get(heading, "?")
    n = index + 1
    return _DIGITS[n] if n < 36 else "@"


def _num(value: float) -> str:
    """A double as absl::StrCat writes it (six significant digits)."""
    return f"{value:.6g}"


class WorldView:
    """The state S_tick of one session, from a keyframe and the ticks after
    it (apply()); its state hash is the server's. A plain value: not
    thread-safe, owned by whoever feeds it."""

    def __init__(self):
        self.session_id = ""
        self.tick = 0
        self.status = world_pb2.EPISODE_STATUS_UNSPECIFIED
        self.state_hash = None
        self.width = self.height = 0
        self.walls = []  # rows of bools
        self.food = set()  # (x, y)
        self.bodies = []
        self.synced = False

    def apply(self, message) -> None:
        """Applies a StreamTicksResponse (or StreamRecordingResponse), or a
        bare Keyframe or Tick."""
        if isinstance(message, world_pb2.Keyframe):
            self.reset(message)
        elif isinstance(message, world_pb2.Tick):
            self.advance(message)
        elif message.HasField("keyframe"):
            self.reset(message.keyframe)
        elif message.HasField("tick"):
            self.advance(message.tick)

    def reset(self, keyframe) -> None:
        """Takes the state of a keyframe."""
        rows = []
        for line in keyframe.maze_text.split("\n"):
            line = line.rstrip("\r")
            if line and not line.startswith(";"):
                rows.append([c == "#" for c in line])
        self.walls = rows
        self.width, self.height = keyframe.width, keyframe.height
        self.food = {(p.x, p.y) for p in keyframe.food}
        events = {b.agent_id: b.event for b in self.bodies} \
            if self.synced and keyframe.tick == self.tick else {}
        self.bodies = []
        for state in keyframe.bodies:
            body = Body(state.agent_id)
            body.x, body.y, body.heading = state.position.x, state.position.y, state.heading
            body.score.CopyFrom(state.score)
            body.active = state.active
            body.scoped = state.spec.HasField("scoped")
            body.event = events.get(state.agent_id) if body.active else None
            self.bodies.append(body)
        self.session_id = keyframe.session_id
        self.tick = keyframe.tick
        self.status = keyframe.status
        self.state_hash = keyframe.state_hash
        self.synced = True

    def advance(self, tick) -> None:
        """Applies the transition of a Tick (S_t to S_{t+1})."""
        by_id = {b.agent_id: b for b in self.bodies}
        seen = set()
        for event in tick.events:
            body = by_id.get(event.agent_id)
            if body is None:
                body = by_id[event.agent_id] = Body(event.agent_id)
                self.bodies.append(body)
            body.x, body.y, body.heading = event.position.x, event.position.y, event.heading
            body.active = True
            body.event = event
            seen.add(event.agent_id)
        for body in self.bodies:
            if body.agent_id not in seen:
                body.active = False
                body.event = None
        for p in tick.food_eaten:
            self.food.discard((p.x, p.y))
        for p in tick.food_added:
            self.food.add((p.x, p.y))
        for score in tick.scores:
            body = by_id.get(score.agent_id)
            if body is not None:
                body.score.CopyFrom(score)
        self.tick = tick.tick + 1
        self.status = tick.status
        self.state_hash = tick.state_hash

    def body(self, agent_id: str):
        """The Body of `agent_id`, or None."""
        return next((b for b in self.bodies if b.agent_id == agent_id), None)

    def is_wall(self, x: int, y: int) -> bool:
        if not (0 <= x < self.width and 0 <= y < self.height) or y >= len(self.walls):
            return True
        row = self.walls[y]
        return x >= len(row) or row[x]

    # --- rendering --------------------------------------------------------

    def render(self, tick_limit: int | None = None, legend: bool = True) -> str:
        """The frame `umwelt watch` draws; every line ends with a newline."""
        if not self.synced:
            return "waiting for the first keyframe\n"
        head = f"session {self.session_id}  tick {self.tick}"
        if tick_limit is not None:
            head += f"/{tick_limit}"
        lines = [f"{head}  {status_name(self.status)}  food {len(self.food)}"]
        lines.extend(self._maze_lines())
        lines.extend(self._body_lines())
        if legend:
            first = self.bodies[0].agent_id if self.bodies else "the first agent"
            text = f"# wall  . free  * food  ^ > v < {first} facing N E S W"
            if len(self.bodies) > 1:
                text += "  2-9 a-z agents 2-35"
            lines.append(text)
        return "\n".join(lines) + "\n"

    def _maze_lines(self) -> list:
        at = {}
        for i, b in enumerate(self.bodies):
            if b.active:
                at.setdefault((b.x, b.y), i)
        border = "#" * (self.width + 2)
        lines = [border]
        for y in range(self.height):
            row = []
            for x in range(self.width):
                i = at.get((x, y))
                if i is not None:
                    row.append(_symbol(i, self.bodies[i].heading))
                elif self.is_wall(x, y):
                    row.append("#")
                else:
                    row.append("*" if (x, y) in self.food else ".")
            lines.append("#" + "".join(row) + "#")
        lines.append(border)
        return lines

    def _body_lines(self) -> list:
        lines = []
        for i, b in enumerate(self.bodies):
            s = b.score
            score = f"food {s.food}  bumps {s.bumps}  steps {s.steps}  idles {s.idles}"
            if not b.active:
                lines.append(f"- {b.agent_id}  left  {score}")
                continue
            line = (f"{_symbol(i, b.heading)} {b.agent_id}  ({b.x},{b.y}) "
                    f"{HEADING_LETTERS.get(b.heading, '?')}  {score}")
            if b.scoped or (b.event is not None and b.event.HasField("reward")):
                line += f"  reward {_num(s.reward)}"
            if b.event is not None:
                ev = b.event
                line += "  idle" if ev.idle else \
                    f"  {_EXPERIMENTS.get(ev.experiment, 'none')} {'ok' if ev.success else 'fail'}"
                if ev.idle:
                    line += " (lagging)"
                if ev.ate_food:
                    line += " ate"
            lines.append(line)
        return lines
