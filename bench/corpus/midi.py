"""Minimal Standard MIDI File reader: tempo map, note span, drum use, time signatures.

Only what the corpus needs to label rendered MIDI: every set_tempo (FF 51) event in seconds,
the first note-on and the last note-off, whether channel 10 (drums) plays, and FF 58 time
signatures. Handles format 0 and 1, running status, sysex and meta events.
"""
import struct


def _varlen(data, pos):
    value = 0
    while True:
        b = data[pos]
        pos += 1
        value = (value << 7) | (b & 0x7F)
        if not b & 0x80:
            return value, pos


def parse_midi(path):
    """The raw events the corpus reads: (tick, us per quarter) tempos, (tick, num, den) time
    signatures, (tick, channel) note-ons and note-offs, and the ticks per quarter. Chunks other
    than MTrk are skipped, as the format asks. Raises ValueError for a file that is not MIDI or
    uses SMPTE time."""
    data = open(path, "rb").read()
    if data[:4] != b"MThd":
        raise ValueError(f"{path}: not a MIDI file")
    hlen = struct.unpack(">I", data[4:8])[0]
    _fmt, ntracks, division = struct.unpack(">HHH", data[8:14])
    if division & 0x8000:
        raise ValueError(f"{path}: SMPTE time division is not supported")
    pos = 8 + hlen
    tempos = []  # (tick, us_per_quarter)
    timesigs = []  # (tick, num, den)
    notes_on = []  # (tick, channel)
    notes_off = []
    tracks = 0
    while tracks < ntracks and pos + 8 <= len(data):
        tlen = struct.unpack(">I", data[pos + 4:pos + 8])[0]
        if data[pos:pos + 4] != b"MTrk":
            pos += 8 + tlen
            continue
        tracks += 1
        p = pos + 8
        end = p + tlen
        tick = 0
        status = 0
        while p < end:
            delta, p = _varlen(data, p)
            tick += delta
            b = data[p]
            if b == 0xFF:
                mtype = data[p + 1]
                mlen, p = _varlen(data, p + 2)
                body = data[p:p + mlen]
                p += mlen
                if mtype == 0x51 and mlen == 3:
                    tempos.append((tick, (body[0] << 16) | (body[1] << 8) | body[2]))
                elif mtype == 0x58 and mlen >= 2:
                    timesigs.append((tick, body[0], 2 ** body[1]))
                elif mtype == 0x2F:
                    break
                continue
            if b in (0xF0, 0xF7):
                slen, p = _varlen(data, p + 1)
                p += slen
                continue
            if b & 0x80:
                status = b
                p += 1
            kind = status & 0xF0
            ch = status & 0x0F
            if kind in (0xC0, 0xD0):
                p += 1
                continue
            d1, d2 = data[p], data[p + 1]
            p += 2
            if kind == 0x90 and d2 > 0:
                notes_on.append((tick, ch))
            elif kind == 0x80 or (kind == 0x90 and d2 == 0):
                notes_off.append((tick, ch))
        pos = end
    return tempos, timesigs, notes_on, notes_off, division


def read_midi(path):
    tempos, timesigs, notes_on, notes_off, division = parse_midi(path)
    tempos.sort()
    if not tempos or tempos[0][0] > 0:
        tempos.insert(0, (0, 500000))  # MIDI default: 120 BPM

    # tick -> seconds through the tempo map
    segs = []  # (tick, seconds, us_per_quarter)
    sec = 0.0
    for i, (t, us) in enumerate(tempos):
        if i > 0:
            pt, _, pus = segs[-1]
            sec += (t - pt) * pus / 1e6 / division
        if segs and segs[-1][0] == t:
            segs[-1] = (t, segs[-1][1], us)
        else:
            segs.append((t, sec, us))

    def to_s(tick):
        lo = segs[0]
        for s in segs:
            if s[0] <= tick:
                lo = s
            else:
                break
        return lo[1] + (tick - lo[0]) * lo[2] / 1e6 / division

    tempo_map = []
    for t, s, us in segs:
        bpm = round(60e6 / us, 3)
        if tempo_map and abs(tempo_map[-1][1] - bpm) < 1e-6:
            continue
        tempo_map.append([round(s, 4), bpm])
    first = min((t for t, _ in notes_on), default=0)
    last = max((t for t, _ in notes_off + notes_on), default=0)
    return {
        "tempo_map": tempo_map,
        "onset_s": round(to_s(first), 4),
        "offset_s": round(to_s(last), 4),
        "has_drums": any(ch == 9 for _, ch in notes_on),
        "time_signatures": [[round(to_s(t), 4), n, d] for t, n, d in timesigs],
    }


def tempo_at(tempo_map, t):
    bpm = tempo_map[0][1]
    for ts, b in tempo_map:
        if ts <= t + 1e-9:
            bpm = b
        else:
            break
    return bpm


def clip_tempo_map(tempo_map, start, end):
    """The tempo map seen in [start, end], re-based so that `start` becomes 0."""
    out = [[0.0, tempo_at(tempo_map, start)]]
    for ts, b in tempo_map:
        if start < ts < end and abs(b - out[-1][1]) > 1e-6:
            out.append([round(ts - start, 4), b])
    return out
