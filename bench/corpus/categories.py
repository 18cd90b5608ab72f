"""Corpus material by category (docs/audio-corpus.md, "Categories"): music without melodic
instruments or with one instrument or voice only, and non-music sounds beyond speech and
noise. Planned after every older item (so those keep their names, audio and mixtures) and
rendered by the renderers here; make_corpus.py calls `plan_categories` and `RENDERERS`.

  percussion  drums only: mma grooves with only MIDI channel 10 kept, and generated drum
              patterns (MIDI, FluidR3_GM's drum kits): backbeat, four-on-the-floor, breakbeat,
              waltz, a drummer practising, claps and stomps, metronomes; crowd clapping in
              time (synthesised); beatbox (espeak-ng syllables on a grid)
  solo        one melodic instrument: mma grooves with one non-drum channel kept, generated
              arpeggios, melodies and strums
  voice       espeak-ng syllables (la, da, na) sung on the pitches of a melody on a beat grid
  crowd       babble of 6-12 espeak-ng voices, cheering crowds
  traffic     road noise with swells, passing cars (Doppler), horns
  appliance   vacuum cleaners, fans, hair dryers
  applause    irregular applause (more of it; older applause items have this category too)

Deterministic: every random choice comes from rng(item id); sox runs with -R.
"""
import array
import math
import os
import random
import re
import subprocess
import wave
import zlib

from midi import read_midi
from midi_write import TPQ, Song, filter_channels, channel_note_counts, channel_programs

RATE = 22050
SF2 = "/usr/share/sounds/sf2/FluidR3_GM.sf2"
PEAK = 10 ** (-1 / 20)  # -1 dBFS, as sox norm -1


def h32(s):
    return zlib.crc32(s.encode()) & 0xFFFFFFFF


def rng(name):
    return random.Random(h32(name))


def split_of(key):
    return "heldout" if h32(key) % 4 == 0 else "train"


def run(cmd):
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed: {r.stderr.decode(errors='replace')[-500:]}")
    return r


# ---------------------------------------------------------------- sample buffers
def read_wav(path):
    """Mono float samples of a 16-bit WAV at RATE (converted by sox when it is not)."""
    with wave.open(path) as w:
        ok = w.getnchannels() == 1 and w.getsampwidth() == 2 and w.getframerate() == RATE
        frames = w.readframes(w.getnframes()) if ok else None
    if not ok:
        conv = path + ".conv.wav"
        run(["sox", "-V1", "-R", path, "-r", str(RATE), "-c", "1", "-b", "16", conv])
        out = read_wav(conv)
        os.remove(conv)
        return out
    a = array.array("h")
    a.frombytes(frames)
    return [v / 32768.0 for v in a]


def write_norm(path, x, peak=PEAK):
    """Write `x` as mono 16-bit WAV at RATE, scaled to `peak` (-1 dBFS: peak-normalised)."""
    m = max(1e-9, max(abs(v) for v in x))
    g = peak / m * 32767
    a = array.array("h", [int(round(v * g)) for v in x])
    with wave.open(path, "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(RATE)
        w.writeframes(a.tobytes())


def add_at(buf, src, t0, gain=1.0):
    i0 = int(round(t0 * RATE))
    if i0 < 0:
        src, i0 = src[-i0:], 0
    n = min(len(src), len(buf) - i0)
    for j in range(n):
        buf[i0 + j] += gain * src[j]


def trim_silence(x, thresh=0.01):
    """Drop leading and trailing samples below `thresh` of the peak (espeak's pauses)."""
    m = max(1e-9, max(abs(v) for v in x)) * thresh
    a = next((i for i, v in enumerate(x) if abs(v) > m), 0)
    b = next((i for i in range(len(x) - 1, -1, -1) if abs(x[i]) > m), len(x) - 1)
    return x[max(0, a - 22):b + 1]


def fade(x, fin_s=0.003, fout_s=0.03):
    n = len(x)
    fi, fo = int(fin_s * RATE), int(fout_s * RATE)
    for i in range(min(fi, n)):
        x[i] *= i / fi
    for i in range(min(fo, n)):
        x[n - 1 - i] *= i / fo
    return x


def white(r, n):
    rnd = r.random
    return [rnd() * 2 - 1 for _ in range(n)]


def pink(r, n):
    """Paul Kellet's economy pink filter on white noise."""
    b0 = b1 = b2 = 0.0
    out = [0.0] * n
    rnd = r.random
    for i in range(n):
        w = rnd() * 2 - 1
        b0 = 0.99765 * b0 + w * 0.0990460
        b1 = 0.96300 * b1 + w * 0.2965164
        b2 = 0.57000 * b2 + w * 1.0526913
        out[i] = (b0 + b1 + b2 + w * 0.1848) * 0.2
    return out


def brown(r, n, leak=0.995):
    out = [0.0] * n
    y = 0.0
    rnd = r.random
    for i in range(n):
        y = leak * y + (rnd() * 2 - 1) * 0.1
        out[i] = y
    return out


def onepole_lp(x, fc):
    a = 1 - math.exp(-2 * math.pi * fc / RATE)
    y = 0.0
    out = [0.0] * len(x)
    for i, v in enumerate(x):
        y += a * (v - y)
        out[i] = y
    return out


def onepole_hp(x, fc):
    lp = onepole_lp(x, fc)
    return [v - l for v, l in zip(x, lp)]


def bandpass(x, fc_of, q, block=64):
    """Biquad band-pass (constant peak gain) whose centre frequency fc_of(i) is re-read every
    `block` samples (a sweeping filter)."""
    out = [0.0] * len(x)
    x1 = x2 = y1 = y2 = 0.0
    b0 = a1 = a2 = 0.0
    for i, v in enumerate(x):
        if i % block == 0:
            w0 = 2 * math.pi * min(fc_of(i), RATE * 0.45) / RATE
            al = math.sin(w0) / (2 * q)
            a0 = 1 + al
            b0, a1, a2 = al / a0, -2 * math.cos(w0) / a0, (1 - al) / a0
        y = b0 * v - b0 * x2 - a1 * y1 - a2 * y2
        x2, x1 = x1, v
        y2, y1 = y1, y
        out[i] = y
    return out


def slow_wobble(r, n, rates=(0.05, 0.3), k=3):
    """A smooth random curve around 0 (sum of k slow sines), amplitude about 1."""
    parts = [(r.uniform(*rates), r.random() * 2 * math.pi, r.uniform(0.5, 1.0)) for _ in range(k)]
    tot = sum(a for _, _, a in parts)
    return [sum(a * math.sin(2 * math.pi * f * i / RATE + p) for f, p, a in parts) / tot for i in range(0, n, 64)]


def curve_at(c, i):
    j = i // 64
    return c[min(j, len(c) - 1)]


def espeak_wav(path, text, voice, speed=160, pitch=50, ssml=False):
    cmd = ["espeak-ng", "-v", voice, "-s", str(speed), "-p", str(pitch), "-w", path]
    if ssml:
        cmd.append("-m")
    run(cmd + [text])


# ---------------------------------------------------------------- drum patterns
KITS = {"standard": 0, "room": 8, "power": 16, "electronic": 24, "tr808": 25, "jazz": 32, "brush": 40}
VEL = {"X": 118, "x": 96, "o": 72, "g": 44}
# GM drum keys: 35/36 kick, 37 side stick, 38 snare, 39 hand clap, 42 closed hi-hat, 44 pedal
# hi-hat, 46 open hi-hat, 49 crash, 51 ride, 41-50 toms, 33/34 metronome click/bell,
# 76/77 high/low wood block. One string per key, one character per sixteenth.
PATTERNS = {
    "backbeat": [{36: "x.......x.x.....", 38: "....x.......x...", 42: "x.o.x.o.x.o.x.o."}],
    "offhat": [{36: "x.......x.......", 38: "....x.......x...", 42: "..x...x...x...x."}],
    "techno": [{36: "X...x...x...x...", 39: "....x.......x...", 46: "..x...x...x...x.",
                42: "gg.ggg.ggg.ggg.g"}],
    "breakbeat": [{36: "x.x.......x.....", 38: "....x..g.g..x..g", 42: "x.x.x.x.x.x.x.x."},
                  {36: "x.x.......xx....", 38: "....x..g.g..x...", 42: "x.x.x.x.x.x.x...",
                   46: "..............x."}],
    "waltz": [{36: "x...........", 38: "....o...o...", 42: "x.g.x.g.x.g."}],
    "jazzwaltz": [{36: "x...........", 51: "x...x..gx...", 44: "....x...x..."}],
    "stompclap": [{35: "x.x.....x.x.....", 39: "....X.......X..."}],
    "clapalong": [{36: "x.......x.......", 39: "....x.......x..."}],
    "clap3": [{36: "x...........", 39: "....x...x..."}],
}
PRACTICE_POOL = {
    4: [PATTERNS["backbeat"][0], PATTERNS["offhat"][0],
        {36: "x.....x...x.....", 38: "....x.......x...", 42: "xgogxgogxgogxgog"},
        {36: "x.........x.....", 38: "........x.......", 42: "x.x.x.x.x.x.x.x."},
        {36: "x.......x.x.....", 38: "....x.......x...", 51: "x.x.x.x.x.x.x.x."},
        {36: "x.......x.......", 38: "....x.......x...", 43: "x.o.x.o.x.o.x.o."}],
    3: [PATTERNS["waltz"][0], PATTERNS["jazzwaltz"][0],
        {36: "x.......x...", 38: "....x.......", 42: "x.x.x.x.x.x."}],
}
FILL_TOMS = [50, 50, 48, 48, 47, 47, 45, 45, 43, 43, 41, 41]


def bar_hits(bar, beats):
    steps = 4 * beats
    hits = []
    for key, s in bar.items():
        assert len(s) == steps, (key, s)
        for k, c in enumerate(s):
            if c != ".":
                hits.append((k, key, VEL[c]))
    return hits


def drum_song(it):
    """A generated drum track (channel 10) as a Song: pattern bars, accents, a crash at the
    start; for the practising drummer, patterns changing every bar or two with fills and
    timing jitter."""
    r = rng(it["id"])
    bpm, beats, bars = it["bpm"], it["beats"], it["bars"]
    s = Song(bpm, beats, 4)
    s.program(0, 9, KITS.get(it["kit"], 0))
    step = TPQ // 4
    jit = it.get("jitter_ms", 0) / 1000.0 * bpm / 60.0 * TPQ  # ms -> ticks

    def hit(tick, key, vel):
        dt = max(-2.5 * jit, min(2.5 * jit, r.gauss(0, jit))) if jit else 0
        s.note(tick + dt, 9, key, vel + r.randint(-6, 6), step)

    if it["pattern"] == "metronome":
        hi, lo = (76, 77) if it["kit"] == "wood" else (34, 33)
        for b in range(bars):
            for q in range(beats):
                s.note((b * beats + q) * TPQ, 9, hi if q == 0 else lo, 120 if q == 0 else 88, step)
        return s
    if it["pattern"] == "practice":
        pool = PRACTICE_POOL[beats]
        b = 0
        while b < bars:
            seg = min(bars - b, r.choice([1, 2, 2]))
            pat = pool[r.randrange(len(pool))]
            fill = r.random() < 0.6
            for k in range(seg):
                base = (b + k) * beats * TPQ
                last = k == seg - 1 and fill and b + k < bars - 1
                start_fill = (beats - 2) * 4 if last else 99
                for st, key, vel in bar_hits(pat, beats):
                    if st < start_fill:
                        hit(base + st * step, key, vel)
                if last:  # tom fill over the last two beats, kick under it
                    for j, st in enumerate(range(start_fill, 4 * beats)):
                        hit(base + st * step, FILL_TOMS[j * len(FILL_TOMS) // 8 % len(FILL_TOMS)], 90 + 3 * j)
                    hit(base + start_fill * step, 36, 90)
                if k == 0 and (b == 0 or fill):
                    hit(base, 49, 104)
            b += seg
        return s
    bar_list = PATTERNS[it["pattern"]]
    for b in range(bars):
        base = b * beats * TPQ
        for st, key, vel in bar_hits(bar_list[b % len(bar_list)], beats):
            hit(base + st * step, key, vel + (8 if st == 0 else 0))
        if b % 8 == 0 and it["pattern"] in ("backbeat", "offhat", "techno", "breakbeat"):
            hit(base, 49, 100)
    return s


# ---------------------------------------------------------------- melodic solos
SCALES = {"major": [0, 2, 4, 5, 7, 9, 11], "minor": [0, 2, 3, 5, 7, 8, 10]}
PROGS = {"major": [[0, 5, 3, 4], [0, 4, 5, 3], [1, 4, 0, 0], [0, 3, 4, 3]],
         "minor": [[0, 3, 4, 0], [0, 5, 2, 6], [0, 3, 6, 4]]}
RHYTHMS = {4: [[1, 1, 1, 1], [2, 1, 1], [1, 1, 2], [2, 2], [1, 0.5, 0.5, 1, 1], [1, 1, 1, 0.5, 0.5]],
           3: [[1, 1, 1], [2, 1], [1, 0.5, 0.5, 1], [3]],
           2: [[1, 1], [0.5, 0.5, 1], [2], [1, 0.5, 0.5]]}


def degree_pitch(root, scale, deg):
    sc = SCALES[scale]
    return root + 12 * (deg // 7) + sc[deg % 7]


def chord_tones(root, scale, deg):
    return [degree_pitch(root, scale, deg + k) for k in (0, 2, 4)]


def melody(r, beats, bars, prog, lo=-3, hi=9):
    """(start_beat, length_beats, scale degree) of a melody in phrases of 4 bars (A A B A),
    chord tones on each bar's first beat; the degrees are relative to the key's root."""
    def phrase(prog):
        notes, deg = [], r.choice([0, 2, 4])
        for b in range(4):
            rh = RHYTHMS[beats][r.randrange(len(RHYTHMS[beats]))]
            t = 0.0
            for k, d in enumerate(rh):
                if k == 0:
                    deg = min((prog[b] + c + 7 * o for c in (0, 2, 4) for o in (-1, 0, 1)),
                              key=lambda x: abs(x - deg) + (99 if not lo <= x <= hi else 0))
                else:
                    deg = max(lo, min(hi, deg + r.choice([-2, -1, -1, 1, 1, 2, 0])))
                notes.append((b * beats + t, d, deg))
                t += d
        return notes

    out = []
    a, bb = phrase(prog), phrase(prog)
    form = [a, a, bb, a]
    for p in range(math.ceil(bars / 4)):
        for t, d, deg in form[p % 4]:
            if p * 4 * beats + t < bars * beats:
                out.append((p * 4 * beats + t, d, deg))
    return out


INSTRUMENTS = {"piano": 0, "marimba": 12, "vibraphone": 11, "nylon-guitar": 24, "steel-guitar": 25,
               "violin": 40, "harp": 46, "clarinet": 71, "flute": 73}


def solo_song(it):
    r = rng(it["id"])
    bpm, beats, bars = it["bpm"], it["beats"], it["bars"]
    s = Song(bpm, beats, 4)
    s.program(0, 0, INSTRUMENTS[it["instrument"]])
    s.control(0, 0, 7, 100)
    root = r.choice([57, 60, 62, 64, 65, 67])
    scale = it.get("scale", "major")
    prog = PROGS[scale][r.randrange(len(PROGS[scale]))]
    style = it["pattern"]

    def vel(beat_pos):
        return (100 if beat_pos == 0 else 84 if beat_pos == int(beat_pos) else 70) + r.randint(-5, 5)

    if style == "arpeggio":  # eighths up and down the chord over two octaves
        for b in range(bars):
            tones = chord_tones(root - 12, scale, prog[b % len(prog)])
            seq = tones + [t + 12 for t in tones] + [tones[0] + 24]
            seq = seq + seq[-2:0:-1]
            for e in range(2 * beats):
                s.note((b * beats * 2 + e) * TPQ // 2, 0, seq[e % len(seq)], vel(e / 2), TPQ)
    elif style == "fingerpick":  # bass on beat 1, chord tones on the eighths after it
        for b in range(bars):
            tones = chord_tones(root - 12, scale, prog[b % len(prog)])
            s.note(b * beats * TPQ, 0, tones[0] - 12, 100, beats * TPQ)
            upper = [tones[1], tones[2], tones[0] + 12, tones[2]]
            for e in range(1, 2 * beats):
                s.note((b * beats * 2 + e) * TPQ // 2, 0, upper[(e - 1) % len(upper)], vel(e / 2), TPQ)
    elif style == "strum":  # a chord strummed on the beats (down) and on some offbeats (up)
        for b in range(bars):
            tones = chord_tones(root - 12, scale, prog[b % len(prog)])
            voicing = [tones[0] - 12, tones[0], tones[1], tones[2], tones[0] + 12]
            for e in range(2 * beats):
                down = e % 2 == 0
                if not down and e not in (3, 5):
                    continue
                order = voicing if down else voicing[::-1][:3]
                for k, p in enumerate(order):
                    s.note((b * beats * 2 + e) * TPQ // 2 + k * 12, 0, p, vel(e / 2) - (0 if down else 14), TPQ // 2)
    else:  # "melody" (legato instruments hold each note), "melody-bass" (piano: chords on beat 1)
        legato = 0.95 if it["instrument"] in ("violin", "flute", "clarinet") else 0.8
        for t, d, deg in melody(r, beats, bars, prog):
            pos = t % beats
            s.note(t * TPQ, 0, degree_pitch(root + 12, scale, deg), vel(pos), d * TPQ * legato)
        if style == "melody-bass":
            for b in range(bars):
                tones = chord_tones(root - 12, scale, prog[b % len(prog)])
                for k, p in enumerate(tones):
                    s.note(b * beats * TPQ, 0, p, 74, beats * TPQ * 0.9)
    return s


# ---------------------------------------------------------------- renderers
def workdir(ctx, it):
    w = os.path.join(ctx.work, it["id"].replace("/", "_"))
    os.makedirs(w, exist_ok=True)
    return w


def fluid_render(mid, out_tmp, end_s, work):
    tmp = os.path.join(work, "fluid.wav")
    run(["fluidsynth", "-ni", "-g", "0.5", "-F", tmp, "-r", str(RATE), SF2, mid])
    run(["sox", "-V1", "-R", tmp, "-r", str(RATE), "-c", "1", "-b", "16", out_tmp, "trim", "0", f"{end_s:.4f}",
         "remix", "-", "norm", "-1"])
    os.remove(tmp)


def render_generated_midi(ctx, it):
    """A generated MIDI file (drums or one instrument), kept as work/<id>/song.mid."""
    work = workdir(ctx, it)
    song = drum_song(it) if it["render"] == "drums" else solo_song(it)
    mid = os.path.join(work, "song.mid")
    song.write(mid)
    info = read_midi(mid)
    fluid_render(mid, it["abs"] + ".tmp.wav", info["offset_s"] + 1.0, work)
    return {"tempo_map": info["tempo_map"], "onset_s": info["onset_s"], "offset_s": info["offset_s"],
            "has_drums": info["has_drums"]}


def keep_channels(full_mid, keep, out_mid):
    """mma output reduced to the drums ("drums") or to one instrument ("solo": the non-drum,
    non-bass channel with the most notes; a bass channel only when nothing else plays).
    Returns the kept channel and its program."""
    if keep == "drums":
        filter_channels(full_mid, out_mid, {9})
        return 9, None
    counts = channel_note_counts(full_mid)
    progs = channel_programs(full_mid)
    cands = [(c not in progs or not 32 <= progs[c] <= 39, n, -c) for c, n in counts.items() if c != 9]
    if not cands:
        raise RuntimeError(f"{full_mid}: no melodic channel")
    ch = -max(cands)[2]
    filter_channels(full_mid, out_mid, {ch})
    return ch, progs.get(ch)


# ---- sung syllables and beatbox: espeak-ng sounds placed on a beat grid
def syllable(work, text, voice, pitch, speed, cents=0, ssml=True):
    """espeak-ng's rendering of one flat syllable, silence trimmed, shifted by `cents` (sox
    pitch). Cached in the item's work folder."""
    key = re.sub(r"[^a-zA-Z0-9]", "_", f"{text}_{voice}_{pitch}_{speed}_{cents}")
    wav = os.path.join(work, f"syl_{key}.wav")
    if not os.path.exists(wav):
        raw = os.path.join(work, f"raw_{key}.wav")
        body = f'<speak><prosody range="0%">{text}</prosody></speak>' if ssml else text
        espeak_wav(raw, body, voice, speed, pitch, ssml)
        if cents:
            shifted = raw + ".p.wav"
            run(["sox", "-V1", "-R", raw, shifted, "pitch", str(cents)])
            os.replace(shifted, raw)
        x = trim_silence(read_wav(raw))
        os.remove(raw)
        write_norm(wav, x, peak=0.9)
    return read_wav(wav)


def grid_meta(bpm, onset, offset, drums):
    return {"tempo_map": [[0.0, float(bpm)]], "onset_s": round(onset, 4), "offset_s": round(offset, 4),
            "has_drums": drums}


def render_sing(ctx, it):
    work = workdir(ctx, it)
    r = rng(it["id"])
    bpm, beats, bars = it["bpm"], it["beats"], it["bars"]
    spb = 60.0 / bpm
    scale = SCALES[it.get("scale", "major")]
    notes = melody(r, beats, bars, PROGS["major"][r.randrange(len(PROGS["major"]))], lo=-2, hi=5)
    buf = [0.0] * int((bars * beats * spb + 2.0) * RATE)
    last = 0.0
    syls = it["syllables"]
    for k, (t, d, deg) in enumerate(notes):
        semis = 12 * (deg // 7) + scale[deg % 7]
        x = syllable(work, syls[k % len(syls)] if r.random() < 0.7 else r.choice(syls), it["voice"], it["pitch"],
                     it["speed"], cents=100 * semis)
        want = int(d * spb * 0.9 * RATE)
        if len(x) < want and d > 1:  # hold long notes: stretch the syllable (sox tempo, pitch kept)
            tmp_in, tmp_out = os.path.join(work, "h_in.wav"), os.path.join(work, "h_out.wav")
            write_norm(tmp_in, x, 0.9)
            run(["sox", "-V1", "-R", tmp_in, tmp_out, "tempo", "-s", f"{max(0.3, len(x) / want):.3f}"])
            x = trim_silence(read_wav(tmp_out))
        x = fade(x[:want], 0.004, 0.06)
        add_at(buf, x, t * spb, 1.0 if t % beats == 0 else 0.85)
        last = max(last, t * spb + len(x) / RATE)
    end = last + 1.0
    write_norm(it["abs"] + ".tmp.wav", buf[:int(end * RATE)])
    for f in os.listdir(work):
        os.remove(os.path.join(work, f))
    return grid_meta(bpm, 0.0, last, False)


BEATBOX = {  # sound name -> (espeak-ng phonemes, level)
    "b": ("[[bU]]", 1.0), "ts": ("[[ts]]", 0.45), "k": ("[[kh]]", 0.8), "pf": ("[[pf]]", 0.8),
}
BEATBOX_PATTERNS = {
    4: [{"b": "x.....x...x.....", "k": "....x.......x...", "ts": "..x.x...x.x...x."},
        {"b": "x.......x.x.....", "pf": "....x.......x...", "ts": "x.x...x.x.x...x."}],
    3: [{"b": "x...........", "k": "....x...x...", "ts": "..x...x...x."}],
}


def render_beatbox(ctx, it):
    work = workdir(ctx, it)
    r = rng(it["id"])
    bpm, beats, bars = it["bpm"], it["beats"], it["bars"]
    spb = 60.0 / bpm
    sounds = {k: fade(syllable(work, ph, it["voice"], it["pitch"], 175, ssml=False), 0.001, 0.02)
              for k, (ph, _l) in BEATBOX.items()}
    buf = [0.0] * int((bars * beats * spb + 2.0) * RATE)
    pats = BEATBOX_PATTERNS[beats]
    last = 0.0
    for b in range(bars):
        pat = pats[(b // 2) % len(pats)]
        for name, s in pat.items():
            for k, c in enumerate(s):
                if c == ".":
                    continue
                t = (b * beats + k / 4) * spb + r.gauss(0, 0.006)
                t = max(0.0, t)
                add_at(buf, sounds[name], t, BEATBOX[name][1] * r.uniform(0.85, 1.0))
                last = max(last, t + len(sounds[name]) / RATE)
    write_norm(it["abs"] + ".tmp.wav", buf[:int((last + 1.0) * RATE)])
    for f in os.listdir(work):
        os.remove(os.path.join(work, f))
    return grid_meta(bpm, 0.0, last, True)


def clap_burst(r, tau_s):
    tau = tau_s * RATE
    return [math.exp(-j / tau) * (r.random() * 2 - 1) for j in range(int(tau * 6))]


def band_clap(x):
    """The band of a hand clap: high-pass ~300 Hz, low-pass ~4 kHz (as the older applause)."""
    hp, lp, prev = 0.0, 0.0, 0.0
    out = [0.0] * len(x)
    for i, v in enumerate(x):
        hp = 0.92 * (hp + v - prev)
        prev = v
        lp += 0.6 * (hp - lp)
        out[i] = lp
    return out


def render_crowdclap(ctx, it):
    """A crowd clapping in time: `people` clappers, each clap on the beat (every beat, or 2 and 4)
    with a personal lag and jitter of a few tens of milliseconds."""
    r = rng(it["id"])
    bpm, beats, bars = it["bpm"], it["beats"], it["bars"]
    spb = 60.0 / bpm
    n = int((bars * beats * spb + 1.5) * RATE)
    buf = [0.0] * n
    last = 0.0
    for _p in range(it["people"]):
        lag = r.gauss(0.0, 0.012)
        tau = r.uniform(0.004, 0.010)
        g = r.uniform(0.3, 1.0)
        for q in range(bars * beats):
            if it["on"] == "24" and q % 2 == 0:
                continue
            t = max(0.0, q * spb + lag + r.gauss(0, 0.01))
            add_at(buf, clap_burst(r, tau), t, g * (1.15 if q % beats == 0 and it["on"] != "24" else 1.0))
            last = max(last, t + 6 * tau)
    onset = 0.0 if it["on"] != "24" else spb
    write_norm(it["abs"] + ".tmp.wav", band_clap(buf[:int((last + 1.0) * RATE)]))
    return grid_meta(bpm, onset, last, True)


# ---- crowds
BABBLE_VOICES = ["en-us", "en-gb", "en-us+f3", "en-us+m3", "en-gb-scotland", "en-029", "en-us+f2", "en-gb+m4",
                 "de", "de+f3", "fr-fr", "fr-fr+m2", "es", "es+f4", "it", "pt", "nl", "pl", "sv", "en-us+f5"]
BABBLE_TEXT = {
    "en": ["I told him we would meet at the station, but he never came.", "Have you tried the new place on the corner?",
           "It was much colder than last year, at least in the mornings.", "No, no, the other one, the blue one.",
           "We should really leave before the traffic gets bad.", "Did you see what happened at the end of the game?",
           "My sister is moving to the city next month.", "That is exactly what I said to her yesterday.",
           "Can you pass me the bread, please?", "Honestly, I think the first version was better."],
    "de": ["Wir haben uns seit Jahren nicht gesehen.", "Kommst du morgen auch zum Essen?",
           "Das Wetter soll am Wochenende besser werden.", "Ich glaube, er hat den Bus verpasst."],
    "fr": ["On se retrouve devant le cinéma à huit heures.", "Tu as vu le match hier soir ?",
           "Je ne sais pas encore si je viens.", "Elle a trouvé un nouvel appartement."],
    "es": ["Nos vemos mañana en la plaza.", "¿Has probado el restaurante nuevo?", "No sé si llegaré a tiempo.",
           "Mi hermano vive cerca del mar."],
    "it": ["Ci vediamo domani davanti alla stazione.", "Hai visto la partita ieri sera?", "Non so ancora se vengo."],
    "pt": ["Vamos jantar juntos no sábado?", "Ele chegou atrasado outra vez.", "Não sei onde deixei as chaves."],
    "nl": ["We zien elkaar morgen bij het station.", "Heb je de wedstrijd gezien?"],
    "pl": ["Spotkamy się jutro na dworcu.", "Widziałeś wczoraj ten mecz?"],
    "sv": ["Vi ses i morgon vid stationen.", "Såg du matchen i går?"],
}
CHEERS = ["yeah!", "woo!", "whoo!", "hey!", "yes!", "come on!", "bravo!", "wow!", "yay!", "go!"]


def babble_layer(work, r, voices, length, tag):
    """`voices` talkers, each speaking sentences with pauses from a random offset to the end."""
    buf = [0.0] * int(length * RATE)
    for v in range(voices):
        voice = BABBLE_VOICES[r.randrange(len(BABBLE_VOICES))]
        lang = voice.split("-")[0].split("+")[0]
        texts = BABBLE_TEXT.get(lang, BABBLE_TEXT["en"])
        k = max(4, int(length / 2.0))
        text = " ".join(texts[r.randrange(len(texts))] for _ in range(k))
        wav = os.path.join(work, f"{tag}_v{v}.wav")
        espeak_wav(wav, text, voice, r.randint(140, 195), r.randint(20, 80))
        x = read_wav(wav)
        os.remove(wav)
        add_at(buf, x, r.uniform(-4.0, 2.5), r.uniform(0.35, 1.0))
    return buf


def applause_layer(r, length, people, env=None):
    """Irregular applause: each clapper at its own 3-5 Hz rate with jitter (never one pulse)."""
    n = int(length * RATE)
    buf = [0.0] * n
    for _ in range(people):
        period = r.uniform(0.18, 0.32)
        tau = r.uniform(0.004, 0.012)
        g = r.uniform(0.3, 1.0)
        start = r.uniform(0.0, 1.5)
        stop = length - r.uniform(0.0, 2.5)
        t = start + r.uniform(0, period)
        while t < stop:
            e = env(t) if env else 1.0
            if e > 0.01:
                add_at(buf, clap_burst(r, tau), t, g * e)
            t += period * r.uniform(0.8, 1.2)
    return band_clap(buf)


def rms(x):
    return math.sqrt(sum(v * v for v in x) / max(1, len(x))) or 1e-9


def render_crowd(ctx, it):
    work = workdir(ctx, it)
    r = rng(it["id"])
    L = it["len"]
    n = int(L * RATE)
    buf = babble_layer(work, r, it["voices"], L, "b")
    bed = rms(buf)
    if it["crowd"] == "cheer":  # a babble bed; applause and a roar swelling in; shouts over it
        swell_t = r.uniform(3.0, 6.0)

        def env(t):
            return min(1.0, max(0.0, (t - swell_t + 1.5) / 3.0))

        ap = applause_layer(r, L, it["people"], env)
        add_at(buf, ap, 0.0, bed / rms(ap) * 10 ** (-1 / 20))
        roar = bandpass(pink(r, n), lambda i: 700.0, 0.8)
        roar = [v * env(i / RATE) for i, v in enumerate(roar)]
        add_at(buf, roar, 0.0, bed / rms(roar) * 10 ** (-8 / 20))
        t = swell_t - 1.0
        k = 0
        while t < L - 1.0:
            wav = os.path.join(work, f"cheer{k}.wav")
            espeak_wav(wav, CHEERS[r.randrange(len(CHEERS))], BABBLE_VOICES[r.randrange(len(BABBLE_VOICES))],
                       r.randint(170, 240), r.randint(60, 99))
            x = trim_silence(read_wav(wav))
            os.remove(wav)
            add_at(buf, x, t, bed / rms(x) * 10 ** (r.uniform(0, 6) / 20))
            t += r.expovariate(1.0 / it["shout_gap_s"])
            k += 1
    pn = pink(r, n)
    add_at(buf, pn, 0.0, rms(buf) / rms(pn) * 10 ** (-18 / 20))  # a little pink noise, 18 dB under
    raw = os.path.join(work, "mix.wav")
    write_norm(raw, buf, 0.5)
    run(["sox", "-V1", "-R", raw, it["abs"] + ".tmp.wav", "reverb", str(it.get("reverb", 40)), "channels", "1",
         "norm", "-1"])
    os.remove(raw)
    return {}


# ---- traffic
def car_pass(r, n, tc, width, amp, bright):
    """A passing car centred at sample tc: tyre noise through a band-pass and an engine tone,
    both falling in pitch as it passes (Doppler), under a slow bell-shaped envelope; `amp` is
    its RMS at the closest point."""
    i0, i1 = max(0, int(tc - 3.5 * width)), min(n, int(tc + 3.5 * width))
    m = i1 - i0
    if m <= 0:
        return i0, []
    dop = r.uniform(0.06, 0.12)
    fc0 = r.uniform(500, 900) * bright
    f_eng = r.uniform(55, 110)

    def shift(i):
        return 1 + dop * math.tanh(-(i + i0 - tc) / (0.6 * width))

    tyre = bandpass(white(r, m), lambda i: fc0 * shift(i), 0.7)
    tyre_g = 1.0 / rms(tyre)
    ph = 0.0
    out = [0.0] * m
    for i in range(m):
        u = (i + i0 - tc) / width
        env = amp / (1.0 + u * u) ** 2
        f = f_eng * shift(i)
        ph += 2 * math.pi * f / RATE
        eng = (math.sin(ph) + 0.5 * math.sin(2 * ph) + 0.25 * math.sin(3 * ph)) / 0.81
        out[i] = env * (tyre[i] * tyre_g + 0.3 * eng)
    return i0, out


def horn(r, length_s):
    f1 = r.uniform(380, 460)
    f2 = f1 * r.choice([1.19, 1.26, 1.33])
    m = int(length_s * RATE)
    out = [0.0] * m
    for i in range(m):
        t = i / RATE
        e = min(1.0, t / 0.02, (length_s - t) / 0.03)
        out[i] = e * sum(math.sin(2 * math.pi * f * k * t) / k for f in (f1, f2) for k in (1, 3, 5))
    return out


def render_traffic(ctx, it):
    """A bed of rumble (low-passed brown noise) and far traffic (low-passed pink noise) under slow
    swells; cars passing at random times (exponential gaps), 6-14 dB over the bed; horns."""
    r = rng(it["id"])
    L = it["len"]
    n = int(L * RATE)
    rumble = onepole_lp(brown(r, n), it.get("base_lp", 400))
    far = onepole_lp(pink(r, n), 1500 * it.get("bright", 1.0))
    gr, gf = 1.0 / rms(rumble), 0.5 / rms(far)
    swell = slow_wobble(r, n, (0.03, 0.15))
    buf = [(a * gr + b * gf) * (1.0 + 0.5 * curve_at(swell, i)) for i, (a, b) in enumerate(zip(rumble, far))]
    bed = rms(buf)
    t = r.uniform(0.0, 2.0)
    while t < L + 2.0:
        i0, x = car_pass(r, n, t * RATE, r.uniform(0.8, 2.0) * RATE * it.get("pass_scale", 1.0),
                         bed * 10 ** (r.uniform(6, 14) / 20), it.get("bright", 1.0))
        for j, v in enumerate(x):
            buf[i0 + j] += v
        t += r.expovariate(1.0 / it["gap_s"]) + 0.5
    for _ in range(it.get("horns", 0)):
        x = horn(r, r.uniform(0.25, 0.9))
        add_at(buf, x, r.uniform(1.0, L - 2.0), bed / rms(x) * 10 ** (r.uniform(6, 12) / 20))
    if it.get("distant"):
        buf = onepole_lp(buf, 900)
    write_norm(it["abs"] + ".tmp.wav", buf)
    return {}


# ---- appliances
def motor(r, n, f0, harmonics, wobble_depth, wobble_rate, ramp_s=0.0):
    """A motor hum at f0 with `harmonics` decaying partials and a slow random pitch wobble."""
    wob = slow_wobble(r, n, wobble_rate)
    amps = [1.0 / (k ** 0.8) * r.uniform(0.6, 1.0) for k in range(1, harmonics + 1)]
    phs = [r.random() * 2 * math.pi for _ in amps]
    ph = 0.0
    out = [0.0] * n
    ramp = ramp_s * RATE
    for i in range(n):
        spin = min(1.0, i / ramp) if ramp else 1.0
        f = f0 * (1 + wobble_depth * curve_at(wob, i)) * (0.3 + 0.7 * spin)
        ph += 2 * math.pi * f / RATE
        out[i] = spin * sum(a * math.sin(k * ph + p) for k, (a, p) in enumerate(zip(amps, phs), start=1))
    return out


def render_appliance(ctx, it):
    r = rng(it["id"])
    L = it["len"]
    n = int(L * RATE)
    kind = it["appliance"]
    if kind == "vacuum":
        hum = motor(r, n, it["f0"], 10, 0.01, (0.1, 0.6), ramp_s=it.get("ramp_s", 0.0))
        air = bandpass(white(r, n), lambda i: it["air_hz"], 1.2)
        suction = slow_wobble(r, n, (0.05, 0.35), 4)  # the nozzle moved over the floor
        buf = [0.35 * h + a * 2.2 * (1.0 + 0.3 * curve_at(suction, i)) for i, (h, a) in enumerate(zip(hum, air))]
    elif kind == "fan":
        blade = motor(r, n, it["f0"], 4, 0.004, (0.05, 0.2))
        air = onepole_lp(pink(r, n), it["air_hz"])
        sweep = slow_wobble(r, n, (1.0 / 14, 1.0 / 8), 2)  # an oscillating fan turns to and fro
        depth = it.get("sweep", 0.0)
        buf = [0.08 * b + 3.0 * a * (1.0 + depth * curve_at(sweep, i)) for i, (b, a) in enumerate(zip(blade, air))]
    else:  # hair dryer: a fast motor whine and loud high-passed airflow; switched to high speed
        change = it.get("switch_s")
        whine = motor(r, n, it["f0"], 6, 0.006, (0.1, 0.5))
        air = onepole_hp(bandpass(white(r, n), lambda i: it["air_hz"] * (1.3 if change and i > change * RATE else 1.0),
                                  0.6), 300)
        buf = [(0.12 * w + 1.8 * a) * (1.35 if change and i > change * RATE else 1.0)
               for i, (w, a) in enumerate(zip(whine, air))]
    write_norm(it["abs"] + ".tmp.wav", buf)
    return {}


def render_applause(ctx, it):
    r = rng(it["id"])
    L = it["len"]
    rise, fall = it.get("rise_s", 1.0), it.get("fall_s", 2.0)

    def env(t):
        return max(0.0, min(1.0, t / rise, (L - t) / fall))

    work = workdir(ctx, it)
    raw = os.path.join(work, "applause.wav")
    write_norm(raw, applause_layer(r, L, it["people"], env), 0.5)
    run(["sox", "-V1", "-R", raw, it["abs"] + ".tmp.wav", "reverb", str(it.get("reverb", 50)), "channels", "1",
         "norm", "-1"])
    os.remove(raw)
    return {}


RENDERERS = {"drums": render_generated_midi, "melody": render_generated_midi, "sing": render_sing,
             "beatbox": render_beatbox, "crowdclap": render_crowdclap, "crowd": render_crowd,
             "traffic": render_traffic, "appliance": render_appliance, "applause": render_applause}


# ---------------------------------------------------------------- the plan
# mma grooves rendered with their drums alone, one style per family across the library
PERC_MMA_STYLES = ["50srock", "8beat", "beguine", "bigband", "bolero", "boneym", "bossanova", "bvfunk", "calypso",
                   "chacha", "countrywaltz", "foxtrot", "jazzwaltz", "jive", "mambo", "polka", "rb", "rhumba",
                   "salsa", "samba", "swing", "tango", "trance", "twist", "waltz", "zydeco"]
# mma grooves rendered with one instrument (keep_channels "solo")
SOLO_MMA_STYLES = ["arpeggio44", "jazzguitar", "ragtime", "pianoballad", "folk", "bossanova", "lullaby", "cubanguitar"]

# (pattern, kit, bpm, beats): generated drum-machine and drummer items
DRUM_ITEMS = [
    ("backbeat", "standard", 90, 4), ("backbeat", "standard", 124, 4), ("backbeat", "room", 104, 4),
    ("backbeat", "power", 132, 4), ("backbeat", "tr808", 96, 4), ("backbeat", "tr808", 124, 4),
    ("backbeat", "electronic", 150, 4), ("backbeat", "jazz", 112, 4),
    ("offhat", "brush", 92, 4), ("offhat", "room", 140, 4), ("offhat", "standard", 116, 4),
    ("techno", "electronic", 128, 4), ("techno", "tr808", 136, 4), ("techno", "power", 125, 4),
    ("techno", "standard", 140, 4),
    ("breakbeat", "standard", 96, 4), ("breakbeat", "room", 110, 4), ("breakbeat", "tr808", 100, 4),
    ("breakbeat", "electronic", 134, 4),
    ("waltz", "brush", 96, 3), ("waltz", "standard", 108, 3), ("waltz", "room", 84, 3),
    ("jazzwaltz", "jazz", 132, 3),
    ("practice", "standard", 100, 4), ("practice", "room", 120, 4), ("practice", "power", 140, 4),
    ("practice", "jazz", 88, 4), ("practice", "brush", 116, 3), ("practice", "room", 126, 3),
    ("stompclap", "standard", 82, 4), ("stompclap", "power", 92, 4),
    ("clapalong", "room", 116, 4), ("clap3", "standard", 100, 3),
    ("metronome", "wood", 60, 4), ("metronome", "wood", 90, 3), ("metronome", "click", 120, 4),
    ("metronome", "click", 150, 3), ("metronome", "wood", 180, 4), ("metronome", "click", 72, 2),
]
# (voice, pitch, bpm, beats) for the beatbox; (people, on, bpm, beats) for claps in time
BEATBOX_ITEMS = [("en-us", 40, 92, 4), ("en-us+m3", 30, 104, 4), ("en-gb", 45, 120, 4), ("en-us", 40, 96, 3)]
CROWDCLAP_ITEMS = [(24, "all", 104, 4), (40, "24", 126, 4), (16, "all", 132, 3)]
# (instrument, style, bpm, beats)
SOLO_ITEMS = [("piano", "arpeggio", 72, 4), ("piano", "melody-bass", 120, 4), ("nylon-guitar", "fingerpick", 90, 3),
              ("steel-guitar", "strum", 110, 4), ("violin", "melody", 66, 4), ("violin", "melody", 104, 2),
              ("flute", "melody", 84, 4), ("flute", "melody", 132, 4), ("marimba", "arpeggio", 140, 4),
              ("marimba", "melody", 108, 3), ("harp", "arpeggio", 76, 3), ("vibraphone", "melody", 96, 4),
              ("clarinet", "melody", 120, 2)]
# (voice, pitch, speed, syllables, bpm, beats)
VOICE_ITEMS = [("en-us+f3", 55, 110, ["la"], 80, 4), ("en-us+f3", 55, 120, ["la", "da"], 116, 4),
               ("en-gb+m3", 35, 110, ["da"], 92, 3), ("en-gb+m3", 35, 120, ["da", "na"], 128, 4),
               ("it+f2", 60, 110, ["na", "la"], 70, 4), ("it+f2", 60, 120, ["la"], 104, 3),
               ("es", 45, 110, ["la", "na"], 100, 4), ("es", 45, 120, ["da"], 140, 4),
               ("de+m2", 30, 110, ["da", "la"], 86, 4), ("de+m2", 30, 120, ["na"], 112, 2)]
# crowd: (kind, voices, people, shout gap s, len s)
CROWD_ITEMS = [("babble", 6, 0, 0, 16), ("babble", 7, 0, 0, 18), ("babble", 8, 0, 0, 20), ("babble", 8, 0, 0, 15),
               ("babble", 9, 0, 0, 18), ("babble", 10, 0, 0, 20), ("babble", 11, 0, 0, 16), ("babble", 12, 0, 0, 20),
               ("cheer", 8, 30, 0.5, 18), ("cheer", 12, 60, 0.25, 20)]
TRAFFIC_ITEMS = [  # (family tag, params)
    ("street", {"gap_s": 4.0, "horns": 1}), ("street", {"gap_s": 3.0, "horns": 0}),
    ("highway", {"gap_s": 0.8, "pass_scale": 0.6, "base_lp": 600, "bright": 1.3}),
    ("highway", {"gap_s": 1.2, "pass_scale": 0.7, "base_lp": 500, "bright": 1.2}),
    ("junction", {"gap_s": 5.0, "horns": 3}), ("junction", {"gap_s": 3.5, "horns": 2}),
    ("distant", {"gap_s": 2.0, "distant": True, "base_lp": 250}),
    ("distant", {"gap_s": 1.5, "distant": True, "base_lp": 300}),
]
APPLIANCE_ITEMS = [  # (family tag, params)
    ("vacuum-upright", {"appliance": "vacuum", "f0": 180, "air_hz": 1800}),
    ("vacuum-upright", {"appliance": "vacuum", "f0": 230, "air_hz": 2400, "ramp_s": 1.5}),
    ("vacuum-canister", {"appliance": "vacuum", "f0": 290, "air_hz": 3000}),
    ("vacuum-canister", {"appliance": "vacuum", "f0": 155, "air_hz": 1400}),
    ("fan-desk", {"appliance": "fan", "f0": 75, "air_hz": 1200, "sweep": 0.45}),
    ("fan-box", {"appliance": "fan", "f0": 50, "air_hz": 700, "sweep": 0.0}),
    ("fan-ceiling", {"appliance": "fan", "f0": 18, "air_hz": 450, "sweep": 0.1}),
    ("hairdryer", {"appliance": "hairdryer", "f0": 330, "air_hz": 2500}),
    ("hairdryer", {"appliance": "hairdryer", "f0": 410, "air_hz": 3200, "switch_s": 8.0}),
]
APPLAUSE_ITEMS = [("hall", {"people": 60, "len": 18, "rise_s": 2.0, "fall_s": 5.0, "reverb": 70}),
                  ("sparse", {"people": 10, "len": 12, "rise_s": 0.5, "fall_s": 4.0, "reverb": 30})]

# start/stop sequences (mix/start_stop_60.. in make_corpus.py) made from these
# (item, music level in dBFS RMS: percussion 4 dB under the older sequences' -20, for its crest)
START_STOP_ITEMS = [("perc/practice_room_120", -24), ("perc/techno_electronic_128", -24),
                    ("solo/violin_melody_104", -20), ("voice/en-us_f3_la_116", -20)]
QUICK = {"perc/backbeat_tr808_124", "perc/metronome_wood_90", "perc/beatbox_en-us_92", "perc/mma_bossanova",
         "solo/piano_arpeggio_72", "voice/en-us_f3_la_80", "crowd/babble8_20", "traffic/street_1",
         "appliance/vacuum-upright_1"}


def bars_for(seconds, bpm, beats):
    return max(4, math.ceil(seconds * bpm / 60.0 / beats))


def plan_categories(args, add, mma_styles, style_family, tempo_for):
    """Append the category items through `add` (make_corpus.plan's). `mma_styles`: the styles
    make_corpus uses; `tempo_for(style, name)`: a tempo in the style's range."""
    items = []
    quick = args.quick

    def put(it):
        if quick and not any(it["id"] == q or it["id"].startswith(q + "_") for q in QUICK):
            return None
        it["split"] = split_of(it["family"])
        items.append(add(it))
        return it

    by_style = {s["style"]: s for s in mma_styles}
    for keep, styles, cat, folder in (("drums", PERC_MMA_STYLES, "percussion", "percussion"),
                                      ("solo", SOLO_MMA_STYLES, "solo", "solo")):
        for st in styles:
            s = by_style.get(st)
            if not s:
                continue
            name = f"{cat}_{st}"
            bpm = tempo_for(s, name)
            put({"id": f"{'perc' if cat == 'percussion' else 'solo'}/mma_{st}_{bpm}",
                 "path": f"music/{folder}/mma_{st}_{bpm}.wav", "kind": "music", "render": "mma",
                 "source": "mma", "category": cat, "style": s["style"], "groove": s["groove"],
                 "family": style_family(s["style"]), "beats": s["beats"], "bpm0": bpm,
                 "bars": bars_for(20.0, bpm, s["beats"]), "meter": f"{s['beats']}/4", "keep": keep})

    for pattern, kit, bpm, beats in DRUM_ITEMS:
        fam = f"perc:{pattern}-{kit}" if pattern != "metronome" else f"perc:metronome-{kit}-{beats}"
        put({"id": f"perc/{pattern}_{kit}_{bpm}", "path": f"music/percussion/{pattern}_{kit}_{bpm}.wav",
             "kind": "music", "render": "drums", "source": "midi (generated)", "category": "percussion",
             "family": fam, "pattern": pattern, "kit": kit, "bpm": bpm, "beats": beats,
             "bars": bars_for(20.0 if pattern != "metronome" else 15.0, bpm, beats), "meter": f"{beats}/4",
             "jitter_ms": 10 if pattern == "practice" else 0})
    for voice, pitch, bpm, beats in BEATBOX_ITEMS:
        vid = voice.replace("+", "_")
        put({"id": f"perc/beatbox_{vid}_{bpm}", "path": f"music/percussion/beatbox_{vid}_{bpm}.wav",
             "kind": "music", "render": "beatbox", "source": "espeak-ng", "category": "percussion",
             "family": f"perc:beatbox-{voice}", "pattern": "beatbox", "voice": voice, "pitch": pitch, "bpm": bpm,
             "beats": beats, "bars": bars_for(16.0, bpm, beats), "meter": f"{beats}/4"})
    for people, on, bpm, beats in CROWDCLAP_ITEMS:
        put({"id": f"perc/crowdclap{people}_{bpm}", "path": f"music/percussion/crowdclap{people}_{bpm}.wav",
             "kind": "music", "render": "crowdclap", "source": "synth (python)", "category": "percussion",
             "family": "perc:crowdclap", "pattern": "claps in time", "people": people, "on": on, "bpm": bpm,
             "beats": beats, "bars": bars_for(15.0, bpm, beats), "meter": f"{beats}/4"})

    for instr, style, bpm, beats in SOLO_ITEMS:
        put({"id": f"solo/{instr}_{style}_{bpm}", "path": f"music/solo/{instr}_{style}_{bpm}.wav",
             "kind": "music", "render": "melody", "source": "midi (generated)", "category": "solo",
             "family": f"solo:{instr}", "instrument": instr, "pattern": style, "bpm": bpm, "beats": beats,
             "bars": bars_for(20.0, bpm, beats), "meter": f"{beats}/4",
             "scale": "minor" if h32(f"{instr}{bpm}") % 3 == 0 else "major"})

    for voice, pitch, speed, syls, bpm, beats in VOICE_ITEMS:
        vid = voice.replace("+", "_")
        put({"id": f"voice/{vid}_{syls[0]}_{bpm}", "path": f"music/voice/{vid}_{syls[0]}_{bpm}.wav",
             "kind": "music", "render": "sing", "source": "espeak-ng", "category": "voice",
             "family": f"voice:{voice}", "voice": voice, "pitch": pitch, "speed": speed, "syllables": syls,
             "bpm": bpm, "beats": beats, "bars": bars_for(18.0, bpm, beats), "meter": f"{beats}/4"})

    for kind, voices, people, gap, length in CROWD_ITEMS:
        tag = f"babble{voices}" if kind == "babble" else f"cheer{people}"
        put({"id": f"crowd/{tag}_{length}", "path": f"noise/crowd/{tag}_{length}.wav", "kind": "noise",
             "render": "crowd", "source": "espeak-ng", "category": "crowd",
             "family": f"crowd:{kind}-{voices if kind == 'babble' else people}", "crowd": kind, "voices": voices,
             "people": people, "shout_gap_s": gap, "len": float(length)})
    counts = {}
    for tag, params in TRAFFIC_ITEMS:
        counts[tag] = counts.get(tag, 0) + 1
        iid = f"traffic/{tag}_{counts[tag]}"
        it = {"id": iid, "path": f"noise/{iid}.wav", "kind": "noise", "render": "traffic", "source": "synth (python)",
              "category": "traffic", "family": f"traffic:{tag}", "len": float(rng(iid).randint(12, 20))}
        it.update(params)
        put(it)
    for tag, params in APPLIANCE_ITEMS:
        counts[tag] = counts.get(tag, 0) + 1
        iid = f"appliance/{tag}_{counts[tag]}"
        it = {"id": iid, "path": f"noise/{iid}.wav", "kind": "noise", "render": "appliance",
              "source": "synth (python)", "category": "appliance", "family": f"appliance:{tag}",
              "len": float(rng(iid).randint(12, 20))}
        it.update(params)
        put(it)
    for tag, params in APPLAUSE_ITEMS:
        it = {"id": f"applause/{tag}", "path": f"noise/applause/{tag}.wav", "kind": "noise", "render": "applause",
              "source": "synth (python)", "category": "applause", "family": f"applause:{tag}"}
        it.update(params)
        put(it)
    return items


def default_category(it):
    """The category of an item planned before categories existed (manifest only)."""
    src, kind = it.get("source"), it.get("kind")
    if kind == "mix":
        return "mix"
    if kind == "silence":
        return "silence"
    if kind == "speech":
        return "speech"
    if src == "mma":
        return "groove"
    if kind == "music":
        return "song"
    if it.get("synth") in ("clap", "applause") or "applause" in it.get("id", ""):
        return "applause"
    if src == "shared/noise" and "static" not in it["id"]:
        return "sound"
    return "noise"
