"""The file format of ``wm_record.py``'s station-input recordings, read by ``wm_replay.py`` and
``wm_analyse.py``: one msgpack map, no pickle (a recording is data one may be sent).

Keys:

- ``format`` / ``version``: ``"omnisoccer-wm-recording"`` / :data:`VERSION`;
- ``seed``, ``minutes``, ``summary``: the match's seed, length and ``Match.run`` summary;
- ``team_of``: (n,) int array, each robot's team;
- ``cycles``: per station cycle and team, ``t``, ``team``, ``obs`` (the observations it got
  since the last cycle, each a team-codec body, so code of another message version refuses
  it), ``ball`` (2,), ``own`` (robot -> its own ball (2,) or None), ``fused`` (2,),
  ``fused_conf``, ``n_opp_conf``, ``several_see_all``, ``true_opp`` (k, 2);
- ``tick_t`` (n,), ``tick_ball`` / ``tick_ball_vel`` (n, 2), ``tick_poses`` / ``tick_twists``
  (n, robots, 3): per control tick.

Arrays are stored as ``[dtype, shape, bytes]`` and come back as read-only NumPy arrays; robot ids
(map keys in ``own``) as ints.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import msgpack
import numpy as np

from omnisoccer.net.channel import team_codec

FORMAT = "omnisoccer-wm-recording"
VERSION = 1
_ARRAY = "__ndarray__"


def _pack(v: Any) -> Any:
    if isinstance(v, np.ndarray):
        return {_ARRAY: [v.dtype.str, list(v.shape), np.ascontiguousarray(v).tobytes()]}
    if isinstance(v, dict):
        return {k: _pack(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_pack(x) for x in v]
    if isinstance(v, np.generic):
        return v.item()
    return v


def _unpack(v: Any) -> Any:
    if isinstance(v, dict):
        if _ARRAY in v:
            dtype, shape, data = v[_ARRAY]
            return np.frombuffer(data, np.dtype(dtype)).reshape(shape)
        return {k: _unpack(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_unpack(x) for x in v]
    return v


def save(path: Path, data: dict) -> None:
    """Write ``data`` (the keys of the module's table; ``cycles[*]["obs"]`` as ``Observation``
    messages) to ``path``."""
    codec = team_codec()
    cycles = [
        {
            **c,
            "obs": [codec.encode(o) for o in c["obs"]],
            "own": [[i, b] for i, b in c["own"].items()],
        }
        for c in data["cycles"]
    ]
    body = {"format": FORMAT, "version": VERSION, **data, "cycles": cycles}
    Path(path).write_bytes(msgpack.packb(_pack(body), use_bin_type=True))


def load(path: Path) -> dict:
    """The recording at ``path``, observations decoded and validated by the team codec.

    Raises:
        ValueError: not a recording of this format and version, or an observation the codec
            refuses (e.g. recorded under an older message version); the text names the file.
    """
    try:
        raw = msgpack.unpackb(Path(path).read_bytes(), raw=False, strict_map_key=False)
    except (ValueError, msgpack.UnpackException) as e:
        raise ValueError(
            f"{path}: not a msgpack file ({e}); old recordings were pickles: "
            "record again with scripts/wm_record.py"
        ) from None
    if not isinstance(raw, dict) or raw.get("format") != FORMAT:
        raise ValueError(f"{path}: not an {FORMAT} file")
    if raw.get("version") != VERSION:
        raise ValueError(f"{path}: recording version {raw.get('version')}, want {VERSION}")
    data = _unpack(raw)
    codec = team_codec()
    for k, c in enumerate(data["cycles"]):
        try:
            c["obs"] = [codec.decode(b) for b in c["obs"]]
        except ValueError as e:  # CodecError: e.g. a message version this code does not read
            raise ValueError(f"{path}: cycle {k}: {e}") from None
        c["own"] = {int(i): b for i, b in c["own"]}
    return data
