"""Networking: codec and signing, transports and faults, the MSL RefBox client and emulator.

Message types live in ``omnisoccer.net.messages`` (import it directly).

    codec:      Codec, CodecError, CodecLimits, codec_for, wire
    signing:    Signer, Verifier, FrameHeader, SigningError, REJECT_REASONS, clock_from_seconds
    channel:    Channel, Received, team_channel, team_codec
    transports: InProcessNetwork, InProcessEndpoint, UdpEndpoint, Endpoint, TransportError
    faults:     FaultConfig, FaultInjector, FaultConfigError
    liveness:   PeerTable, PeerEvent, LivenessError
    links:      StationLink, RobotLink, STATION_ID
    refbox:     RefBoxClient, RefBoxClientConfig, RefBoxCommand, Command, RefereeState,
                NulFramer, parse_command, parse_legacy, apply_command, game_state_message,
                RefBoxEmulator, WorldState, WsRobot, WsBall, WsObstacle, WorldStateValidator
"""

from omnisoccer.net.channel import Channel, Received, team_channel, team_codec
from omnisoccer.net.codec import Codec, CodecError, CodecLimits, codec_for, wire
from omnisoccer.net.faults import FaultConfig, FaultConfigError, FaultInjector
from omnisoccer.net.links import STATION_ID, RobotLink, StationLink
from omnisoccer.net.liveness import LivenessError, PeerEvent, PeerTable
from omnisoccer.net.refbox import (
    RefBoxClient,
    RefBoxClientConfig,
    RefBoxConfigError,
    game_state_message,
)
from omnisoccer.net.refbox_emulator import RefBoxEmulator, ScriptStep, parse_script
from omnisoccer.net.refbox_protocol import (
    Command,
    NulFramer,
    Phase,
    Play,
    RefBoxCommand,
    RefBoxProtocolError,
    RefereeState,
    apply_command,
    parse_command,
    parse_legacy,
)
from omnisoccer.net.signing import (
    REJECT_REASONS,
    FrameHeader,
    Signer,
    SigningError,
    Verifier,
    clock_from_seconds,
    seconds_to_ticks,
    wall_clock_ticks,
)
from omnisoccer.net.transport import (
    Endpoint,
    InProcessEndpoint,
    InProcessNetwork,
    TransportError,
    UdpEndpoint,
)
from omnisoccer.net.worldstate import (
    WorldState,
    WorldStateError,
    WorldStateValidator,
    WsBall,
    WsObstacle,
    WsRobot,
    encode_worldstate,
    world_state_from_model,
)

__all__ = [  # noqa: RUF022 - grouped, not sorted
    # codec
    "Codec",
    "CodecError",
    "CodecLimits",
    "codec_for",
    "wire",
    # signing
    "REJECT_REASONS",
    "FrameHeader",
    "Signer",
    "SigningError",
    "Verifier",
    "clock_from_seconds",
    "seconds_to_ticks",
    "wall_clock_ticks",
    # channel and transports
    "Channel",
    "Received",
    "team_channel",
    "team_codec",
    "Endpoint",
    "InProcessEndpoint",
    "InProcessNetwork",
    "TransportError",
    "UdpEndpoint",
    # faults and liveness
    "FaultConfig",
    "FaultConfigError",
    "FaultInjector",
    "LivenessError",
    "PeerEvent",
    "PeerTable",
    # links
    "STATION_ID",
    "RobotLink",
    "StationLink",
    # refbox protocol and game state
    "Command",
    "NulFramer",
    "Phase",
    "Play",
    "RefBoxCommand",
    "RefBoxProtocolError",
    "RefereeState",
    "apply_command",
    "parse_command",
    "parse_legacy",
    # refbox client, emulator, world state
    "RefBoxClient",
    "RefBoxClientConfig",
    "RefBoxConfigError",
    "game_state_message",
    "RefBoxEmulator",
    "ScriptStep",
    "parse_script",
    "WorldState",
    "WorldStateError",
    "WorldStateValidator",
    "WsBall",
    "WsObstacle",
    "WsRobot",
    "encode_worldstate",
    "world_state_from_model",
]
