"""Pure helpers of bag replay: topic remapping rules and restamping of serialised messages."""

from __future__ import annotations

from collections.abc import Sequence
import struct

#: CDR encapsulation identifiers (first two bytes of a serialised message).
_CDR_BE, _CDR_LE = b'\x00\x00', b'\x00\x01'


def parse_remaps(rules: Sequence[str]) -> dict[str, str]:
    """Turn ``['/from:=/to', ...]`` into a mapping; raise ValueError on a malformed rule."""
    mapping: dict[str, str] = {}
    for rule in rules:
        source, sep, target = rule.partition(':=')
        if not sep or not source.startswith('/') or not target.startswith('/') or ' ' in rule:
            raise ValueError(f'remap rule {rule!r} must look like /from:=/to')
        mapping[source] = target
    return mapping


def restamp_cdr(data: bytes, sec: int, nanosec: int) -> bytes:
    """CDR bytes of a message whose first field is a std_msgs/Header, with a new stamp.

    The stamp (int32 sec, uint32 nanosec) sits right after the 4-byte encapsulation header.
    """
    if len(data) < 12:
        raise ValueError('serialised message too short to hold a header stamp')
    kind = data[:2]
    if kind not in (_CDR_BE, _CDR_LE):
        raise ValueError(f'unsupported CDR encapsulation {kind.hex()}')
    layout = '<iI' if kind == _CDR_LE else '>iI'
    return data[:4] + struct.pack(layout, int(sec), int(nanosec)) + data[12:]


def replay_offsets(times_ns: Sequence[int], rate: float) -> list[float]:
    """Seconds after the start at which each message is due when played at ``rate``."""
    if rate <= 0.0:
        raise ValueError('rate must be positive')
    if not times_ns:
        return []
    first = times_ns[0]
    return [(t - first) * 1e-9 / rate for t in times_ns]
