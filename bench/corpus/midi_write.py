"""Minimal Standard MIDI File writer and channel filter for the corpus.

`write_midi` writes a format-0 file from absolute-tick events; `filter_channels` copies a MIDI
file keeping its meta and sysex events and only the channel events of the given channels (used
to render an mma groove's drums alone, or one of its instruments). Standard library only.
"""
import struct

from midi import _varlen as _read_varlen  # the reader's own decoding

TPQ = 480  # ticks per quarter note of the files written here


def _varlen(value):
    out = [value & 0x7F]
    value >>= 7
    while value:
        out.append(0x80 | (value & 0x7F))
        value >>= 7
    return bytes(reversed(out))


def _track(events):
    """events: (abs_tick, order, raw bytes) -> an MTrk chunk (sorted, end-of-track appended)."""
    body = bytearray()
    last = 0
    end = 0
    for tick, _order, raw in sorted(events, key=lambda e: (e[0], e[1])):
        if raw[:2] == b"\xff\x2f":
            end = max(end, tick)
            continue
        body += _varlen(tick - last) + raw
        last = tick
    body += _varlen(max(0, end - last)) + b"\xff\x2f\x00"
    return b"MTrk" + struct.pack(">I", len(body)) + bytes(body)


def tempo_event(bpm):
    us = int(round(60e6 / bpm))
    return b"\xff\x51\x03" + bytes([(us >> 16) & 0xFF, (us >> 8) & 0xFF, us & 0xFF])


def timesig_event(num, den=4):
    return b"\xff\x58\x04" + bytes([num, {2: 1, 4: 2, 8: 3}[den], 24, 8])


class Song:
    """Events on one track: notes (tick, channel, key, velocity, length in ticks), program
    changes, tempo and time signature. Note-offs sort before note-ons at the same tick."""

    def __init__(self, bpm, num=4, den=4):
        self.events = [(0, 0, timesig_event(num, den)), (0, 0, tempo_event(bpm))]

    def program(self, tick, ch, prog, bank=None):
        if bank is not None:
            self.events.append((tick, 1, bytes([0xB0 | ch, 0, bank])))
        self.events.append((tick, 2, bytes([0xC0 | ch, prog])))

    def control(self, tick, ch, cc, value):
        self.events.append((tick, 2, bytes([0xB0 | ch, cc, value])))

    def note(self, tick, ch, key, vel, length):
        tick = max(0, int(tick))
        vel = max(1, min(127, int(vel)))
        self.events.append((tick, 4, bytes([0x90 | ch, key, vel])))
        self.events.append((tick + max(1, int(length)), 3, bytes([0x80 | ch, key, 0])))

    def write(self, path):
        end = max(t for t, _, _ in self.events)
        trk = _track(self.events + [(end + TPQ // 4, 9, b"\xff\x2f\x00")])
        open(path, "wb").write(b"MThd" + struct.pack(">IHHH", 6, 0, 1, TPQ) + trk)


def _events_of_track(data, p, end):
    """(abs_tick, order, raw bytes, channel or None) of one MTrk body; running status expanded."""
    tick = 0
    status = 0
    order = 0
    out = []
    while p < end:
        delta, p = _read_varlen(data, p)
        tick += delta
        order += 1
        b = data[p]
        if b == 0xFF:
            mlen, q = _read_varlen(data, p + 2)
            out.append((tick, order, bytes(data[p:q + mlen]), None))
            p = q + mlen
            if out[-1][2][1] == 0x2F:
                break
            continue
        if b in (0xF0, 0xF7):
            slen, q = _read_varlen(data, p + 1)
            out.append((tick, order, bytes(data[p:q + slen]), None))
            p = q + slen
            continue
        if b & 0x80:
            status = b
            p += 1
        kind = status & 0xF0
        n = 1 if kind in (0xC0, 0xD0) else 2
        out.append((tick, order, bytes([status]) + bytes(data[p:p + n]), status & 0x0F))
        p += n
    return out


def filter_channels(src, dst, keep):
    """Copy `src` to `dst` with only the channel events of the channels in `keep` (0-based,
    9 = drums); meta events (tempo, time signature, names) and sysex are kept, tracks too."""
    data = open(src, "rb").read()
    if data[:4] != b"MThd":
        raise ValueError(f"{src}: not a MIDI file")
    hlen = struct.unpack(">I", data[4:8])[0]
    fmt, ntracks, division = struct.unpack(">HHH", data[8:14])
    pos = 8 + hlen
    tracks = []
    while len(tracks) < ntracks and pos + 8 <= len(data):
        tlen = struct.unpack(">I", data[pos + 4:pos + 8])[0]
        if data[pos:pos + 4] == b"MTrk":
            evs = _events_of_track(data, pos + 8, pos + 8 + tlen)
            tracks.append([(t, o, raw) for t, o, raw, ch in evs if ch is None or ch in keep])
        pos += 8 + tlen
    out = b"MThd" + struct.pack(">IHHH", 6, fmt, len(tracks), division)
    out += b"".join(_track(t) for t in tracks)
    open(dst, "wb").write(out)


def channel_note_counts(path):
    """{channel: number of note-ons} of a MIDI file."""
    from midi import parse_midi
    _t, _s, notes_on, _off, _div = parse_midi(path)
    counts = {}
    for _tick, ch in notes_on:
        counts[ch] = counts.get(ch, 0) + 1
    return counts


def channel_programs(path):
    """{channel: the first program change on it} of a MIDI file."""
    data = open(path, "rb").read()
    hlen = struct.unpack(">I", data[4:8])[0]
    ntracks = struct.unpack(">H", data[10:12])[0]
    pos = 8 + hlen
    progs = {}
    seen = 0
    while seen < ntracks and pos + 8 <= len(data):
        tlen = struct.unpack(">I", data[pos + 4:pos + 8])[0]
        if data[pos:pos + 4] == b"MTrk":
            seen += 1
            for tick, _o, raw, ch in sorted(_events_of_track(data, pos + 8, pos + 8 + tlen)):
                if ch is not None and raw[0] & 0xF0 == 0xC0:
                    progs.setdefault(ch, raw[1])
        pos += 8 + tlen
    return progs
