#!/usr/bin/env python3
"""Is the MIDI quarter note a beat of this music? A check of the corpus' tempo labels from the
MIDI files alone (no audio, no analyzer), so it can be run on both splits.

The corpus labels MIDI-sourced music with its MIDI tempo, in quarter notes per minute. That is
only right when the quarter note is a metrical level. For each file this prints, for grids of
several periods (in quarters), the share of grid points that carry a note onset (best phase,
within 1/16 of a quarter), over all notes and over the drums (channel 10). A beat level is
nearly fully covered. A label is suspect when the quarter grid is covered less than 0.8 while a
grid not an octave away from it (0.75, 1.5, 2/3 or 4/3 quarters) is covered 0.95 or more: then
the notes move on a pulse that the quarter note cuts across. The drums row is printed to look
at, not used by the rule. A grid spanning fewer than 16 points is not scored ("-").

What it cannot see: a felt beat of 1.5 quarters over eighths that fill the quarter grid (mma
afro-cuban, a 6/8 written as 3/4, covers the quarter grid fully). "Not flagged" is not "right".

  bench/corpus/midi_beat_check.py FILE.mid ...   (or a folder: every *.mid in it, and every
                                                  work/*/song.mid of a corpus folder)

Run on 2026-12-23 over the 31 openmsx MIDIs and the 242 rendered mma songs it flagged three:
mma ballad68 (a 6/8 ballad written with 4 beats a bar: 2/3 and 4/3 covered 1.00, the quarter
0.52), openmsx the_fast_route and busy_schedule (dotted eighths: 0.75 covered 0.99-1.00, the
quarter 0.66-0.68). Their labels are in FELT_BEAT_PER_QUARTER and FELT_BEAT_OPENMSX
(make_corpus.py, docs/audio-corpus.md).
"""
import bisect
import os
import struct
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from midi import parse_midi  # noqa: E402

PERIODS = [1, 0.75, 1.5, 2 / 3, 4 / 3, 0.5, 2, 3]  # in quarters
NOT_OCTAVES = (0.75, 1.5, 2 / 3, 4 / 3)


def note_onsets(path):
    """(tick, channel) of every note-on, and the ticks per quarter."""
    _tempos, _timesigs, notes_on, _notes_off, division = parse_midi(path)
    return notes_on, division


MIN_GRID_POINTS = 16  # fewer: too short to say (a single onset covers every grid)


def coverage(ticks, division, period_q, tol_q=1 / 16):
    """Best-phase share of the grid points (period_q quarters apart) within tol_q of an onset,
    or None when the onsets span fewer than MIN_GRID_POINTS of them."""
    if not ticks or (max(ticks) - min(ticks)) / (period_q * division) + 1 < MIN_GRID_POINTS:
        return None
    s = sorted(set(ticks))
    per, tol = period_q * division, tol_q * division
    best = 0.0
    for phase in range(0, max(1, int(per)), max(1, division // 24)):
        n = hit = 0
        g = s[0] + phase
        while g <= s[-1]:
            i = bisect.bisect_left(s, g - tol)
            n += 1
            hit += i < len(s) and s[i] <= g + tol
            g += per
        if n:
            best = max(best, hit / n)
    return best


def check(path):
    onsets, division = note_onsets(path)
    rows = {}
    for name, ticks in (("all", [t for t, _ in onsets]), ("drums", [t for t, c in onsets if c == 9])):
        rows[name] = {q: coverage(ticks, division, q) for q in PERIODS} if ticks else None
    a = rows["all"] or {}
    suspect = (a.get(1) is not None and a[1] < 0.8 and
               any(a.get(q) is not None and a[q] >= 0.95 for q in NOT_OCTAVES))
    return rows, suspect


def files(args):
    for a in args:
        if os.path.isdir(a):
            for f in sorted(os.listdir(a)):
                if f.endswith(".mid"):
                    yield os.path.join(a, f)
            work = os.path.join(a, "work")
            if os.path.isdir(work):
                for d in sorted(os.listdir(work)):
                    song = os.path.join(work, d, "song.mid")
                    if os.path.exists(song):
                        yield song
        else:
            yield a


def main():
    if len(sys.argv) < 2 or sys.argv[1] in ("-h", "--help"):
        print(__doc__)
        return 2
    flagged = failed = 0
    for path in files(sys.argv[1:]):
        # A rendered corpus song is work/<item>/song.mid: name it by its item.
        name = path.split(os.sep)[-2] if os.path.basename(path) == "song.mid" else os.path.basename(path)
        try:
            rows, suspect = check(path)
        except (ValueError, IndexError, struct.error, OSError) as e:
            failed += 1
            print(f"ERROR   {name[:34]:34s} | {e}")
            continue
        flagged += suspect
        parts = []
        for kind, cov in rows.items():
            cells = " ".join(f"{q:.2f}:" + ("-" if c is None else f"{c:.2f}") for q, c in cov.items()) if cov else "-"
            parts.append(f"{kind}: {cells}")
        print(f"{'SUSPECT ' if suspect else '        '}{name[:34]:34s} | " + " | ".join(parts))
    print(f"{flagged} suspect, {failed} unreadable", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
