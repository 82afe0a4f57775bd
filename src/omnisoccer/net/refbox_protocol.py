"""The MSL RefBox 2.0 protocol, without sockets: framing, commands, game state, legacy codes.

See ``docs/msl-protocol.md``. Every message both ways is one JSON object followed by a NUL
byte; :class:`NulFramer` splits a byte stream into messages, keeps partial ones across reads,
and drops (and counts) a buffer that passes 100,000 characters without a NUL, as the RefBox
does. :func:`parse_command` validates one command object; :func:`parse_legacy` reads the 2009
single-character protocol; :func:`apply_command` folds a command into a :class:`RefereeState`
(pure: a new state per command, so a burst of commands is simply applied in order).
"""

from __future__ import annotations

import dataclasses
import enum
import json
from collections import Counter
from dataclasses import dataclass
from typing import Annotated

import msgspec

MAX_MESSAGE_CHARS = 100_000
REFBOX_PORT = 28097
#: RefBox ``targetTeam`` addresses of the home and the away team.
TEAM_ADDRESSES = ("224.16.32.201", "224.16.32.202")
LOCALHOST_MULTICAST = "224.16.32.127"  # the league team list's `LOCALHOST` entry


class RefBoxProtocolError(ValueError):
    """A RefBox message that is not valid JSON, not an object, or not a known command."""


class Command(enum.StrEnum):
    """Every RefBox 2.0 command (docs/msl-protocol.md)."""

    START = "START"
    STOP = "STOP"
    DROP_BALL = "DROP_BALL"
    PARK = "PARK"
    END_PART = "END_PART"
    RESET = "RESET"
    WELCOME = "WELCOME"
    TESTMODE_ON = "TESTMODE_ON"
    TESTMODE_OFF = "TESTMODE_OFF"
    FIRST_HALF = "FIRST_HALF"
    SECOND_HALF = "SECOND_HALF"
    FIRST_HALF_OVERTIME = "FIRST_HALF_OVERTIME"
    SECOND_HALF_OVERTIME = "SECOND_HALF_OVERTIME"
    HALF_TIME = "HALF_TIME"
    END_GAME = "END_GAME"
    GAMEOVER = "GAMEOVER"
    KICKOFF = "KICKOFF"
    FREEKICK = "FREEKICK"
    GOALKICK = "GOALKICK"
    THROWIN = "THROWIN"
    CORNER = "CORNER"
    PENALTY = "PENALTY"
    GOAL = "GOAL"
    SUBGOAL = "SUBGOAL"
    YELLOW_CARD = "YELLOW_CARD"
    RED_CARD = "RED_CARD"
    DOUBLE_YELLOW = "DOUBLE_YELLOW"
    REPAIR = "REPAIR"
    REPAIR_END = "REPAIR_END"
    SUBSTITUTION = "SUBSTITUTION"
    IS_ALIVE = "IS_ALIVE"


SET_PIECES = frozenset(
    {
        Command.KICKOFF,
        Command.FREEKICK,
        Command.GOALKICK,
        Command.THROWIN,
        Command.CORNER,
        Command.PENALTY,
    }
)
ROBOT_COMMANDS = frozenset(
    {Command.REPAIR, Command.REPAIR_END, Command.SUBSTITUTION, Command.IS_ALIVE}
)


@dataclass(frozen=True)
class RefBoxCommand:
    """One command from the RefBox.

    Attributes:
        command: which command.
        target_team: multicast address of the team it is for, ``""`` for both.
        robot_id: robot number for robot-specific commands, else None.
    """

    command: Command
    target_team: str = ""
    robot_id: int | None = None

    def to_json(self) -> dict:
        """The wire object (what the RefBox sends, before the NUL)."""
        obj: dict = {"command": self.command.value, "targetTeam": self.target_team}
        if self.robot_id is not None:
            obj["robotID"] = self.robot_id
        return obj

    def encode(self) -> bytes:
        """JSON + NUL, ready to write to the socket."""
        return json.dumps(self.to_json(), separators=(",", ":")).encode() + b"\0"


class NulFramer:
    """Splits a NUL-delimited byte stream into text messages.

    Args:
        max_chars: a buffer that grows past this without a NUL is dropped (and counted), and
            the rest of that message is discarded up to its NUL.

    Attributes:
        overflows: buffers dropped for exceeding ``max_chars``.
        bad_utf8: messages that were not valid UTF-8 (dropped).
    """

    def __init__(self, max_chars: int = MAX_MESSAGE_CHARS) -> None:
        self.max_chars = max_chars
        self._buf = bytearray()
        self._discarding = False
        self.overflows = 0
        self.bad_utf8 = 0

    def feed(self, data: bytes) -> list[str]:
        """Messages completed by ``data`` (possibly none), in order."""
        out: list[str] = []
        parts = data.split(b"\0")
        for i, part in enumerate(parts):
            last = i == len(parts) - 1
            if self._discarding:
                if not last:
                    self._discarding = False  # the NUL ending the oversized message
                continue
            self._buf += part
            if len(self._buf) > self.max_chars:
                self._buf.clear()
                self.overflows += 1
                self._discarding = last
                continue
            if last:
                break
            raw, self._buf = bytes(self._buf), bytearray()
            if not raw.strip():
                continue
            try:
                out.append(raw.decode("utf-8"))
            except UnicodeDecodeError:
                self.bad_utf8 += 1
        return out

    @property
    def pending(self) -> int:
        """Bytes buffered of an incomplete message."""
        return len(self._buf)


class _CommandWire(msgspec.Struct):
    """A command object as the RefBox sends it (other keys ignored)."""

    command: Command
    targetTeam: str = ""  # noqa: N815 - the wire's names
    robotID: Annotated[int, msgspec.Meta(ge=0, le=255)] | None = None  # noqa: N815


_COMMAND = msgspec.json.Decoder(_CommandWire)


def parse_command(text: str) -> RefBoxCommand:
    """Validate one RefBox command message.

    Raises:
        RefBoxProtocolError: not JSON, not an object, unknown command, bad ``targetTeam`` or
            ``robotID`` (an int 0..255) types, or a robot command without ``robotID``; the
            text names the key.
    """
    try:
        w = _COMMAND.decode(text)
    except msgspec.DecodeError as e:  # ValidationError too: bad JSON, a key of the wrong type
        raise RefBoxProtocolError(f"bad RefBox message: {e}") from None
    if w.command in ROBOT_COMMANDS and w.robotID is None:
        raise RefBoxProtocolError(f"{w.command} needs a robotID")
    return RefBoxCommand(w.command, w.targetTeam, w.robotID)


# ----------------------------------------------------------------------------- legacy (2009)
_LEGACY_FLOW = {
    "S": Command.STOP,
    "s": Command.START,
    "N": Command.DROP_BALL,
    "L": Command.PARK,
    "1": Command.FIRST_HALF,
    "2": Command.SECOND_HALF,
    "3": Command.FIRST_HALF_OVERTIME,
    "4": Command.SECOND_HALF_OVERTIME,
    "h": Command.HALF_TIME,
    "e": Command.END_GAME,
    "z": Command.GAMEOVER,
}
_LEGACY_TEAM = {
    "K": Command.KICKOFF,
    "F": Command.FREEKICK,
    "G": Command.GOALKICK,
    "T": Command.THROWIN,
    "C": Command.CORNER,
    "P": Command.PENALTY,
    "A": Command.GOAL,
    "D": Command.SUBGOAL,
    "O": Command.REPAIR,
    "I": Command.REPAIR_END,
    "R": Command.RED_CARD,
    "Y": Command.YELLOW_CARD,
    "J": Command.DOUBLE_YELLOW,
    "B": Command.DOUBLE_YELLOW,
}


def parse_legacy(
    data: str, cyan: str = "cyan", magenta: str = "magenta", unknown: Counter[str] | None = None
) -> list[RefBoxCommand]:
    """Commands of the legacy single-character protocol (upper case cyan, lower magenta).

    Args:
        data: received characters; whitespace and NUL are ignored.
        cyan: ``target_team`` to give cyan commands (e.g. our multicast address if we are cyan).
        magenta: ``target_team`` for magenta commands.
        unknown: if given, counts characters that are not legacy commands.

    Returns:
        The commands in order (the legacy protocol carries no robot id, so repair commands
        have ``robot_id=None``).
    """
    out: list[RefBoxCommand] = []
    for ch in data:
        if ch in _LEGACY_FLOW:
            out.append(RefBoxCommand(_LEGACY_FLOW[ch]))
        elif ch.upper() in _LEGACY_TEAM and ch.isalpha():
            out.append(RefBoxCommand(_LEGACY_TEAM[ch.upper()], cyan if ch.isupper() else magenta))
        elif not (ch.isspace() or ch == "\0") and unknown is not None:
            unknown[ch] += 1
    return out


# ----------------------------------------------------------------------------- game state
class Phase(enum.StrEnum):
    """Period of the match."""

    PRE_GAME = "pre_game"
    FIRST_HALF = "first_half"
    HALF_TIME = "half_time"
    SECOND_HALF = "second_half"
    FIRST_HALF_OVERTIME = "first_half_overtime"
    SECOND_HALF_OVERTIME = "second_half_overtime"
    ENDED = "ended"


class Play(enum.StrEnum):
    """What the robots may do right now."""

    STOPPED = "stopped"
    RUNNING = "running"
    SET_PIECE = "set_piece"  # see RefereeState.set_piece / ours
    PARKED = "parked"


@dataclass(frozen=True)
class TeamTally:
    """Goals and cards of one team."""

    goals: int = 0
    yellow: int = 0
    red: int = 0
    double_yellow: int = 0


@dataclass(frozen=True)
class RefereeState:
    """The game state as our base station knows it from the RefBox.

    Attributes:
        phase: period of the match.
        play: stopped, running, a set piece, or parked.
        set_piece: the pending set piece (a :data:`SET_PIECES` command or DROP_BALL), or None.
        ours: True if the last team-targeted command was for us, False if for them, None if
            for both (or none yet).
        last: the last command applied (None before the first).
        us, them: goals and cards.
        robots_in_repair: our robot ids sent out for repair.
        test_mode: RefBox test mode on.
        welcomed: the RefBox sent WELCOME.
        n_commands: commands applied so far.
    """

    phase: Phase = Phase.PRE_GAME
    play: Play = Play.STOPPED
    set_piece: Command | None = None
    ours: bool | None = None
    last: Command | None = None
    us: TeamTally = TeamTally()
    them: TeamTally = TeamTally()
    robots_in_repair: frozenset[int] = frozenset()
    test_mode: bool = False
    welcomed: bool = False
    n_commands: int = 0


_PHASES = {
    Command.FIRST_HALF: Phase.FIRST_HALF,
    Command.SECOND_HALF: Phase.SECOND_HALF,
    Command.FIRST_HALF_OVERTIME: Phase.FIRST_HALF_OVERTIME,
    Command.SECOND_HALF_OVERTIME: Phase.SECOND_HALF_OVERTIME,
    Command.HALF_TIME: Phase.HALF_TIME,
    Command.END_GAME: Phase.ENDED,
    Command.GAMEOVER: Phase.ENDED,
}
_CARDS = {
    Command.YELLOW_CARD: "yellow",
    Command.RED_CARD: "red",
    Command.DOUBLE_YELLOW: "double_yellow",
}


def _tally(t: TeamTally, name: str, d: int) -> TeamTally:
    return dataclasses.replace(t, **{name: max(getattr(t, name) + d, 0)})


def apply_command(state: RefereeState, cmd: RefBoxCommand, our_team: str) -> RefereeState:
    """The state after ``cmd`` (pure).

    Args:
        state: the state before.
        cmd: the command.
        our_team: our multicast address (``targetTeam`` value that means us).
    """
    c = cmd.command
    ours = None if cmd.target_team == "" else cmd.target_team == our_team
    rep = dataclasses.replace
    s = rep(state, last=c, n_commands=state.n_commands + 1)
    if c is Command.RESET:
        return RefereeState(welcomed=state.welcomed, last=c, n_commands=s.n_commands)
    if c is Command.START:
        return rep(s, play=Play.RUNNING, set_piece=None)
    if c is Command.STOP:
        return rep(s, play=Play.STOPPED, set_piece=None)
    if c in SET_PIECES or c is Command.DROP_BALL:
        who = None if c is Command.DROP_BALL else ours
        return rep(s, play=Play.SET_PIECE, set_piece=c, ours=who)
    if c is Command.PARK:
        return rep(s, play=Play.PARKED, set_piece=None)
    if c in _PHASES:
        stop = c in (Command.HALF_TIME, Command.END_GAME, Command.GAMEOVER)
        return rep(s, phase=_PHASES[c], play=Play.STOPPED if stop else s.play)
    if c is Command.END_PART:
        nxt = {Phase.FIRST_HALF: Phase.HALF_TIME, Phase.FIRST_HALF_OVERTIME: Phase.HALF_TIME}
        return rep(s, phase=nxt.get(s.phase, Phase.ENDED), play=Play.STOPPED, set_piece=None)
    if c in (Command.GOAL, Command.SUBGOAL) or c in _CARDS:
        if ours is None:
            return s  # a goal or card for nobody in particular changes no tally
        field, d = ("goals", 1 if c is Command.GOAL else -1) if c not in _CARDS else (_CARDS[c], 1)
        key = "us" if ours else "them"
        return rep(s, **{key: _tally(getattr(s, key), field, d)})
    if c in (Command.REPAIR, Command.REPAIR_END) and ours and cmd.robot_id is not None:
        out = s.robots_in_repair
        out = out | {cmd.robot_id} if c is Command.REPAIR else out - {cmd.robot_id}
        return rep(s, robots_in_repair=out)
    if c in (Command.TESTMODE_ON, Command.TESTMODE_OFF):
        return rep(s, test_mode=c is Command.TESTMODE_ON)
    if c is Command.WELCOME:
        return rep(s, welcomed=True)
    return s  # SUBSTITUTION, IS_ALIVE, repair for the other team: no state change
