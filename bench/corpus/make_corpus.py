#!/usr/bin/env python3
"""Renders DanceCraft's analyzer evaluation corpus and writes its manifest.json.

Run through scripts/make_audio_corpus.sh (see docs/audio-corpus.md). Deterministic: every
random choice comes from a hash of the item's name, mma is seeded (RndSeed), and a file that
is already rendered (its .meta.json sidecar exists) is kept. Needs only the Python standard
library plus mma, fluidsynth, espeak-ng and sox.
"""
import argparse
import array
import concurrent.futures as cf
import hashlib
import json
import math
import os
import random
import re
import subprocess
import sys
import threading
import wave
import zlib

sys.dont_write_bytecode = True  # keep the source tree clean
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from midi import read_midi, clip_tempo_map, tempo_at  # noqa: E402
import categories  # noqa: E402

RATE = 22050
SF2 = "/usr/share/sounds/sf2/FluidR3_GM.sf2"
MMA_STDLIB = "/usr/share/mma/lib/stdlib"
OPENMSX = "/usr/share/games/openttd/baseset/openmsx"
WESNOTH = "/usr/share/games/wesnoth/1.16/data/core/music"
SLOW_FAST_BPM = 100.0  # music_type: "slow" below, "fast" at or above
VERSION = 3  # 2: felt-beat labels (FELT_BEAT_PER_QUARTER, FELT_BEAT_OPENMSX); 3: categories (categories.py)


def h32(s):
    return zlib.crc32(s.encode()) & 0xFFFFFFFF


def rng(name):
    return random.Random(h32(name))


def music_type(bpm):
    return "slow" if bpm < SLOW_FAST_BPM else "fast"


# ---------------------------------------------------------------- split rule
def style_family(style):
    """mma style file name without its pace prefix and meter/variant digits:
    slowblues, blues128, blues68, fastblues -> blues; rock-128 -> rock."""
    f = style.lower()
    for pre in ("slow", "fast"):
        if f.startswith(pre) and len(f) > len(pre) + 2:
            f = f[len(pre):]
    f = re.sub(r"[-_]?\d+$", "", f)
    return f


def split_of(key):
    """heldout when crc32(key) % 4 == 0 (about a quarter), else train."""
    return "heldout" if h32(key) % 4 == 0 else "train"


# ---------------------------------------------------------------- mma styles
# Quarter-note tempo ranges (BPM) a dancer would expect for the style; default 95..150.
TEMPO_RANGES = [
    (r"vienesewaltz", 160, 180), (r"fastwaltz|fastjazzwaltz", 150, 180),
    (r"waltz", 84, 120), (r"quickstep", 165, 180), (r"jive|twist|50srock|charleston", 140, 176),
    (r"fastswing|bebop|fastblues|bluegrass|dixie", 150, 180), (r"salsa|mambo|merengue", 150, 180),
    (r"tango|lighttango", 116, 132), (r"chacha", 110, 126), (r"rhumba|jazzrhumba|bolero$", 96, 110),
    (r"slowbolero|son$", 80, 100), (r"samba|bossanova", 96, 132), (r"boneym|trance|8beat", 118, 138),
    (r"bvfunk|dsoul|rb$|strut", 88, 112), (r"polka|march|68march|bwmarch|dixiemarch", 108, 128),
    (r"ska|calypso|zydeco", 120, 160), (r"foxtrot|broadway$|showtune|softshoe", 104, 124),
    (r"ballad|lullaby|hymn|spiritual|slow|rb-ballad|evansish|nitejazz|mellowjazz", 60, 96),
    (r"blues|countryblues", 72, 110), (r"rock|folkrock|60srock|bubblerock|jazzrock|softrock", 100, 150),
    (r"swing|easyswing|countryswing|westernswing|bigband|jazzcombo|modernjazz", 110, 170),
]
# Not used for tempo: compound/odd meters whose felt beat is not the MIDI quarter note,
# metronomes and the empty style.
EXCLUDED_STYLES = {"68swing", "arpeggio68", "blues68", "metronome68", "68march", "jazz-54",
                   "metronome", "metronome3", "metronome6", "none", "march"}

# Styles written in 4/4 whose felt beat is not the MIDI quarter note, kept in the corpus (their
# items, and the mixtures built on them, stay where they are) but labelled with their felt beat:
# MIDI tempo x factor. ballad68 is a 6/8 ballad written with 4 beats to the bar (its chords fall
# on 1, 1.66, 2.33, 3, ...; its doc: "you'll probably need to multiply the 'real' tempo by 2"),
# so its dotted quarter is two MIDI quarters. Labelled at the MIDI quarter until 2026-12-23, it
# read as a 3:2 error wherever the tracker found its eighth-note pulse (1.5 quarters), which is
# x3 of the dotted quarter.
FELT_BEAT_PER_QUARTER = {"ballad68": 0.5}
# The same for openmsx MIDIs, by file name. These two repeat every three MIDI quarters (the files
# carry no time signature) but their notes, drums above all, move in dotted eighths, four to that
# bar (a swing written in sixteenths): the dotted-eighth
# grid is covered 0.99-1.00, the quarter grid 0.66-0.68 (bench/corpus/midi_beat_check.py, which
# flags nothing else among the 31 MIDIs and 242 mma songs but ballad68).
FELT_BEAT_OPENMSX = {"the_fast_route": 4 / 3, "busy_schedule": 4 / 3}

PROGRESSIONS = [
    ["C", "Am", "F", "G"], ["C", "G", "Am", "F"], ["Dm7", "G7", "Cmaj7", "Cmaj7"],
    ["Am", "Dm", "E7", "Am"], ["C", "C", "F", "F", "C", "C", "G7", "G7"],
    ["F", "Bb", "C7", "F"], ["Em", "C", "G", "D"], ["G", "Em", "C", "D7"],
]


def mma_styles():
    out = []
    for fn in sorted(os.listdir(MMA_STDLIB)):
        if not fn.endswith(".mma"):
            continue
        style = fn[:-4]
        if style in EXCLUDED_STYLES:
            continue
        text = open(os.path.join(MMA_STDLIB, fn), encoding="latin-1").read()
        m = re.search(r"^\s*DefGroove\s+(\S+)", text, re.M | re.I)
        if not m:
            continue
        t = re.search(r"^\s*Time\s+(\d+)", text, re.M | re.I)
        beats = int(t.group(1)) if t else 4
        if beats not in (2, 3, 4):
            continue
        lo, hi = 95, 150
        for pat, a, b in TEMPO_RANGES:
            if re.search(pat, style):
                lo, hi = a, b
                break
        out.append({"style": style, "groove": m.group(1), "beats": beats, "lo": lo, "hi": hi})
    return out


# ---------------------------------------------------------------- shell helpers
def run(cmd, **kw):
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, **kw)
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed: {r.stderr.decode(errors='replace')[-500:]}")
    return r


def sox_rms(path):
    r = run(["sox", path, "-n", "stat"])
    m = re.search(r"RMS\s+amplitude:\s+([0-9.eE+-]+)", r.stderr.decode())
    return float(m.group(1)) if m else 0.0


def duration(path):
    with wave.open(path) as w:
        return w.getnframes() / w.getframerate()


def gain_to(path, dbfs):
    """sox gain (dB) that brings `path` to an RMS of `dbfs`."""
    rms = max(sox_rms(path), 1e-9)
    return dbfs - 20 * math.log10(rms)


def write_wav(path, samples):
    a = array.array("h", (max(-32767, min(32767, int(round(s * 32767)))) for s in samples))
    with wave.open(path, "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(RATE)
        w.writeframes(a.tobytes())


def to_corpus_wav(src, dst, trim=None, gain_db=None, extra=(), repeatable=False):
    # repeatable (category items): sox -R seeds its dither, so a rerun gives the same bytes
    cmd = ["sox", "-V1"] + (["-R"] if repeatable else []) + [src, "-r", str(RATE), "-c", "1", "-b", "16", dst]
    if trim:
        cmd += ["trim", f"{trim[0]:.4f}", f"{trim[1]:.4f}"]
    if gain_db is not None:
        cmd += ["gain", f"{gain_db:.3f}"]
    cmd += list(extra)
    run(cmd)


# ---------------------------------------------------------------- item renderers
class Ctx:
    def __init__(self, out, shared):
        self.out = out
        self.shared = shared
        self.work = os.path.join(out, "work")


def render_mma(ctx, it):
    work = os.path.join(ctx.work, it["id"].replace("/", "_"))
    os.makedirs(work, exist_ok=True)
    r = rng(it["id"])
    prog = PROGRESSIONS[r.randrange(len(PROGRESSIONS))]
    beats = it["beats"]
    lines = [f"// DanceCraft corpus item {it['id']}", f"RndSeed {h32(it['id']) % 100000}",
             f"Tempo {it['bpm0']}", f"Groove {it['groove']}"]
    changes = it.get("changes", [])  # (bar, bpm, ramp_beats or 0)
    bar = 1
    n = it["bars"]
    while bar <= n:
        for cb, cbpm, ramp in changes:
            if cb == bar:
                lines.append(f"Tempo {cbpm} {ramp}" if ramp else f"Tempo {cbpm}")
        lines.append(f"{bar} {prog[(bar - 1) % len(prog)]}")
        bar += 1
    mma_path = os.path.join(work, "song.mma")
    open(mma_path, "w").write("\n".join(lines) + "\n")
    mid = os.path.join(work, "song.mid")
    run(["mma", "-w", mma_path, "-f", mid])
    kept = None
    if it.get("keep"):  # category items: the drums alone, or one instrument (song.mid: what is heard)
        full = os.path.join(work, "full.mid")
        os.replace(mid, full)
        kept = categories.keep_channels(full, it["keep"], mid)
    info = read_midi(mid)
    tmp = os.path.join(work, "fluid.wav")
    run(["fluidsynth", "-ni", "-g", "0.5", "-F", tmp, "-r", str(RATE), SF2, mid])
    end = info["offset_s"] + 1.0
    # category items mix down before normalising, so that the mono file peaks at -1 dBFS
    to_corpus_wav(tmp, it["abs"] + ".tmp.wav", trim=(0, end), extra=(["remix", "-"] if kept else []) + ["norm", "-1"],
                  repeatable=bool(kept))
    os.remove(tmp)
    tm = clip_tempo_map(info["tempo_map"], 0, end)
    meta = {"tempo_map": tm, "onset_s": info["onset_s"], "offset_s": info["offset_s"],
            "has_drums": info["has_drums"], "mma_source": lines}
    if kept:
        meta["kept_channel"] = kept[0] + 1
        if kept[1] is not None:
            meta["program"] = kept[1]
    return meta


def render_openmsx(ctx, it):
    work = os.path.join(ctx.work, it["id"].replace("/", "_"))
    os.makedirs(work, exist_ok=True)
    info = read_midi(it["midi"])
    tmp = os.path.join(work, "fluid.wav")
    run(["fluidsynth", "-ni", "-g", "0.5", "-F", tmp, "-r", str(RATE), SF2, it["midi"]])
    start = info["onset_s"]
    end = min(info["offset_s"], start + it["max_s"])
    to_corpus_wav(tmp, it["abs"] + ".tmp.wav", trim=(start, end - start), extra=["norm", "-1"])
    os.remove(tmp)
    tm = clip_tempo_map(info["tempo_map"], start, end)
    return {"tempo_map": tm, "onset_s": 0.0, "offset_s": round(end - start, 4),
            "has_drums": info["has_drums"],
            "time_signatures": [ts for ts in info["time_signatures"] if ts[0] <= end]}


def render_ogg_excerpt(ctx, it):
    to_corpus_wav(it["src"], it["abs"] + ".tmp.wav", trim=(it["start"], it["len"]), extra=["norm", "-1"])
    return {"onset_s": 0.0, "offset_s": round(duration(it["abs"] + ".tmp.wav"), 4)}


def render_espeak(ctx, it):
    work = os.path.join(ctx.work, it["id"].replace("/", "_"))
    os.makedirs(work, exist_ok=True)
    tmp = os.path.join(work, "espeak.wav")
    run(["espeak-ng", "-v", it["voice"], "-s", str(it["speed"]), "-p", str(it["pitch"]), "-w", tmp, it["text"]])
    to_corpus_wav(tmp, it["abs"] + ".tmp.wav", gain_db=None, extra=["norm", "-3"])
    os.remove(tmp)
    return {}


def render_sox_noise(ctx, it):
    tmp = it["abs"] + ".raw.wav"
    run(["sox", "-V1", "-R", "-n", "-r", str(RATE), "-c", "1", "-b", "16", tmp, "synth", str(it["len"]), it["color"],
         "vol", "0.5"])
    to_corpus_wav(tmp, it["abs"] + ".tmp.wav", gain_db=gain_to(tmp, it["level_dbfs"]))
    os.remove(tmp)
    return {}


def synth_samples(it):
    r = rng(it["id"])
    n = int(it["len"] * RATE)
    x = [0.0] * n
    if it["synth"] == "hum":
        f0 = it["f0"]
        amps = [1.0, 0.5, 0.35, 0.2, 0.12, 0.08]
        for k, a in enumerate(amps, start=1):
            ph = r.random() * 2 * math.pi
            w = 2 * math.pi * f0 * k / RATE
            for i in range(n):
                x[i] += a * math.sin(w * i + ph)
        for i in range(n):
            x[i] += 0.02 * (r.random() - 0.5)
    elif it["synth"] in ("clap", "applause"):
        # noise bursts: 2-25 ms decay, band-limited by a one-pole high-pass and low-pass
        if it["synth"] == "clap":
            times, t = [], 0.2
            while t < it["len"] - 0.2:  # one irregular clapper (never periodic)
                times.append(t)
                t += r.uniform(0.12, 0.9)
            clappers = [times]
        else:
            clappers = []
            for _ in range(it.get("people", 24)):
                period = r.uniform(0.18, 0.32)
                t = r.uniform(0, period)
                ts = []
                while t < it["len"]:
                    ts.append(t)
                    t += period * r.uniform(0.8, 1.2)
                clappers.append(ts)
        for ts in clappers:
            tau = r.uniform(0.004, 0.012) * RATE
            gain = r.uniform(0.3, 1.0)
            for t0 in ts:
                i0 = int(t0 * RATE)
                for j in range(int(tau * 6)):
                    if i0 + j >= n:
                        break
                    x[i0 + j] += gain * math.exp(-j / tau) * (r.random() * 2 - 1)
        hp, lp, y = 0.0, 0.0, 0.0
        prev = 0.0
        for i in range(n):  # high-pass ~300 Hz then low-pass ~4 kHz
            hp = 0.92 * (hp + x[i] - prev)
            prev = x[i]
            lp += 0.6 * (hp - lp)
            x[i] = lp
    peak = max(1e-9, max(abs(v) for v in x))
    return [v / peak * 0.9 for v in x]


def render_synth(ctx, it):
    tmp = it["abs"] + ".raw.wav"
    write_wav(tmp, synth_samples(it))
    to_corpus_wav(tmp, it["abs"] + ".tmp.wav", gain_db=gain_to(tmp, it["level_dbfs"]))
    os.remove(tmp)
    return {}


def render_silence(ctx, it):
    run(["sox", "-V1", "-n", "-r", str(RATE), "-c", "1", "-b", "16", it["abs"] + ".tmp.wav", "trim", "0", str(it["len"])])
    return {}


def component_path(ctx, comp):
    return comp["abs"] if "abs" in comp else comp["path"]


def render_mix(ctx, it):
    """Mixes: music at level_db plus an other layer (speech/noise) at other_db, or sequences."""
    work = os.path.join(ctx.work, it["id"].replace("/", "_"))
    os.makedirs(work, exist_ok=True)
    m = it["music"]
    mpath = component_path(ctx, m)
    mus = os.path.join(work, "music.wav")
    rep = bool(it.get("category"))  # category sequences: sox -R throughout
    to_corpus_wav(mpath, mus, trim=(it["music_start"], it["music_len"]), repeatable=rep)
    mus_g = os.path.join(work, "music_g.wav")
    to_corpus_wav(mus, mus_g, gain_db=gain_to(mus, it["music_dbfs"]), repeatable=rep)
    out = it["abs"] + ".tmp.wav"
    if it["mix"] == "alone":
        os.replace(mus_g, out)
    elif it["mix"] in ("speech_over_music", "music_over_noise"):
        o = it["other"]
        oth = os.path.join(work, "other.wav")
        # loop the other layer to the music's length, then set its level
        to_corpus_wav(component_path(ctx, o), oth, extra=["repeat", "4", "trim", "0", f"{it['music_len']:.3f}"])
        oth_g = os.path.join(work, "other_g.wav")
        to_corpus_wav(oth, oth_g, gain_db=gain_to(oth, it["other_dbfs"]))
        run(["sox", "-V1", "-m", mus_g, oth_g, "-b", "16", out])
    elif it["mix"] == "start_stop":
        pre = os.path.join(work, "pre.wav")
        post = os.path.join(work, "post.wav")
        sx = ["sox", "-V1"] + (["-R"] if rep else [])
        if it["pre"] == "silence":
            run(sx + ["-n", "-r", str(RATE), "-c", "1", "-b", "16", pre, "trim", "0", str(it["pre_s"])])
        else:
            sp = os.path.join(work, "speech.wav")
            to_corpus_wav(component_path(ctx, it["other"]), sp, extra=["repeat", "3", "trim", "0", str(it["pre_s"])])
            to_corpus_wav(sp, pre, gain_db=gain_to(sp, -22), extra=["pad", "0", str(max(0.0, it["pre_s"] - duration(sp)))])
        run(sx + ["-n", "-r", str(RATE), "-c", "1", "-b", "16", post, "trim", "0", str(it["post_s"])])
        run(sx + [pre, mus_g, post, "-b", "16", out])
    for f in os.listdir(work):
        os.remove(os.path.join(work, f))
    os.rmdir(work)
    return {}


RENDERERS = {"mma": render_mma, "openmsx": render_openmsx, "ogg": render_ogg_excerpt,
             "espeak": render_espeak, "sox_noise": render_sox_noise, "synth": render_synth,
             "silence": render_silence, "mix": render_mix}
RENDERERS.update(categories.RENDERERS)

# ---------------------------------------------------------------- the plan
TEXTS = {
    "en": ["The train to the coast leaves at half past nine from platform four.",
           "Please remember to switch off the lights when you leave the room.",
           "Yesterday we walked along the river and watched the boats go by.",
           "Our meeting has been moved to Thursday afternoon because of the holiday.",
           "She said the weather would clear up by the evening, but it kept raining."],
    "de": ["Der Zug nach Hamburg hat heute leider zwanzig Minuten Verspätung.",
           "Bitte schließen Sie die Tür, wenn Sie den Raum verlassen."],
    "fr": ["Le train pour Marseille part à neuf heures et demie du quai numéro quatre.",
           "Nous avons marché le long de la rivière pendant tout l'après-midi."],
    "es": ["El tren hacia la costa sale a las nueve y media desde el andén cuatro.",
           "Ayer caminamos por el parque y hablamos de nuestros planes para el verano."],
    "it": ["Il treno per Roma parte alle nove e mezza dal binario quattro.",
           "Domani andremo al mercato a comprare frutta e verdura fresca."],
    "pt": ["O comboio para o Porto parte às nove e meia da plataforma quatro.",
           "Ontem fomos ao cinema e depois jantámos num restaurante pequeno."],
}
VOICES = ["en-us", "en-gb", "en-us+f3", "en-gb-scotland", "en-029", "en-us+m3", "de", "de+f2", "fr-fr",
          "fr-be+f4", "es", "es-419+m2", "it", "pt", "pt-br+f1", "nl", "pl", "sv", "ru", "hi", "fi", "cs",
          "en-us+f5", "en-gb-x-rp+m5"]


def plan(args):
    items = []
    quick = args.quick
    styles = mma_styles()
    if quick:
        styles = [s for s in styles if h32(s["style"]) % 7 == 0][:12]

    def add(it):
        it["abs"] = os.path.join(args.out, it["path"][:-4]) if "path" in it else None
        items.append(it)
        return it

    # mma grooves: two tempi per style (one in quick mode), spread over the style's range
    mma_items = []
    for s in styles:
        fam = style_family(s["style"])
        k = 1 if quick else 2
        for i in range(k):
            name = f"{s['style']}_{i}"
            r = rng(name)
            frac = (i + 0.5) / k + r.uniform(-0.15, 0.15) / k
            bpm = int(round(s["lo"] + (s["hi"] - s["lo"]) * frac))
            bars = max(4, math.ceil(24.0 * bpm / 60.0 / s["beats"]))
            it = add({"id": f"mma/{s['style']}_{bpm}", "path": f"music/mma/{s['style']}_{bpm}.wav",
                      "kind": "music", "render": "mma", "source": "mma", "style": s["style"],
                      "groove": s["groove"], "family": fam, "split": split_of(fam), "beats": s["beats"],
                      "bpm0": bpm, "bars": bars, "meter": f"{s['beats']}/4"})
            mma_items.append(it)
    # tempo changes: sudden (one step) and gradual (mma's "Tempo N beats" ramp)
    drum_styles = [s for s in styles if s["style"] not in
                   {"arpeggio44", "arpeggiowaltz", "folk", "folkballad", "gypsyjazz", "hymn", "jazzguitar",
                    "lullaby", "popspiritual", "ragtime", "showtune", "stringballad", "slowspiritual",
                    "cubanguitar", "boggiewoggie"}]
    n_changes = 2 if quick else 28
    for j in range(n_changes):
        s = drum_styles[(j * 7 + 3) % len(drum_styles)]
        fam = style_family(s["style"])
        name = f"change_{j}_{s['style']}"
        r = rng(name)
        gradual = j % 2 == 1
        t1 = int(round(r.uniform(max(70, s["lo"] - 10), min(180, s["hi"] + 10))))
        ratio = r.choice([0.75, 0.8, 0.85, 1.15, 1.2, 1.3])
        t2 = int(round(min(180, max(70, t1 * ratio))))
        bar_change = max(3, math.ceil(12.0 * t1 / 60.0 / s["beats"]))
        bars2 = math.ceil(14.0 * t2 / 60.0 / s["beats"])
        ramp = 4 * s["beats"] if gradual else 0
        tag = "ramp" if gradual else "step"
        add({"id": f"mma/{s['style']}_{tag}_{t1}_{t2}", "path": f"music/mma-change/{s['style']}_{tag}_{t1}_{t2}.wav",
             "kind": "music", "render": "mma", "source": "mma", "style": s["style"], "groove": s["groove"],
             "family": fam, "split": split_of(fam), "beats": s["beats"], "bpm0": t1,
             "bars": bar_change + bars2 - 1, "changes": [(bar_change, t2, ramp)],
             "tempo_change": "gradual" if gradual else "sudden", "meter": f"{s['beats']}/4"})

    # openmsx MIDIs, first 60 s from the first note (45 s in quick mode)
    if os.path.isdir(OPENMSX):
        mids = sorted(f for f in os.listdir(OPENMSX) if f.endswith(".mid"))
        if quick:
            mids = mids[:2]
        for f in mids:
            base = f[:-4]
            add({"id": f"openmsx/{base}", "path": f"music/openmsx/{base}.wav", "kind": "music",
                 "render": "openmsx", "source": "openmsx", "style": "openmsx", "family": f"openmsx:{base}",
                 "split": split_of("openmsx:" + base), "midi": os.path.join(OPENMSX, f),
                 "max_s": 45 if quick else 60})

    # wesnoth orchestral music (pace not labelled): 30 s from 15 s in
    if os.path.isdir(WESNOTH) and not quick:
        for f in sorted(os.listdir(WESNOTH)):
            if not f.endswith(".ogg") or f.startswith("silence") or f.startswith("defeat") or f.startswith("victory"):
                continue
            base = f[:-4]
            add({"id": f"wesnoth/{base}", "path": f"music/wesnoth/{base}.wav", "kind": "music",
                 "render": "ogg", "source": "wesnoth-1.16-music", "family": f"wesnoth:{base}",
                 "split": split_of("wesnoth:" + base), "src": os.path.join(WESNOTH, f), "start": 15.0,
                 "len": 30.0})

    # espeak-ng speech: 1-4 sentences, several voices and speeds
    voices = VOICES[:3] if quick else VOICES
    for i, v in enumerate(voices):
        lang = v.split("-")[0].split("+")[0]
        texts = TEXTS.get(lang, TEXTS["en"])
        r = rng("espeak" + v)
        k = r.randint(1, 3)
        text = " ".join(texts[(i + j) % len(texts)] for j in range(k))
        vid = v.replace("+", "_")
        add({"id": f"espeak/{vid}", "path": f"speech/espeak/{vid}.wav", "kind": "speech", "render": "espeak",
             "source": "espeak-ng", "family": f"espeak:{lang}", "split": split_of("espeak:" + lang), "voice": v,
             "speed": r.randint(135, 185), "pitch": r.randint(30, 70), "text": text})

    # noise: sox colours at several levels, hum, clapping, applause-like crowds
    noises = []
    for color in ("whitenoise", "pinknoise", "brownnoise"):
        for lvl in (-20, -30, -40):
            noises.append({"id": f"sox/{color}_{-lvl}", "render": "sox_noise", "color": color, "level_dbfs": lvl,
                           "family": f"sox:{color}", "source": "sox"})
    for f0 in (50, 60):
        for lvl in (-25, -40):
            noises.append({"id": f"synth/hum{f0}_{-lvl}", "render": "synth", "synth": "hum", "f0": f0,
                           "level_dbfs": lvl, "family": "synth:hum", "source": "synth (python)"})
    for lvl in (-20, -30):
        noises.append({"id": f"synth/clap_{-lvl}", "render": "synth", "synth": "clap", "level_dbfs": lvl,
                       "family": "synth:clap", "source": "synth (python)"})
        for people in (8, 30):
            noises.append({"id": f"synth/applause{people}_{-lvl}", "render": "synth", "synth": "applause",
                           "people": people, "level_dbfs": lvl, "family": "synth:applause",
                           "source": "synth (python)"})
    if quick:
        noises = noises[1:2] + noises[9:10]
    for nz in noises:
        nz.update({"path": f"noise/{nz['id']}.wav", "kind": "noise", "split": split_of(nz["family"]), "len": 10.0})
        add(nz)

    # silence and room tone
    add({"id": "silence/digital", "path": "silence/digital.wav", "kind": "silence", "render": "silence",
         "source": "sox", "family": "silence", "split": "train", "len": 10.0})
    if not quick:
        add({"id": "silence/digital_h", "path": "silence/digital_h.wav", "kind": "silence", "render": "silence",
             "source": "sox", "family": "silence", "split": "heldout", "len": 10.0})
        for color, lvl, sp in (("pinknoise", -60, "train"), ("brownnoise", -60, "heldout"),
                               ("whitenoise", -70, "train"), ("pinknoise", -66, "heldout")):
            add({"id": f"silence/room_{color}_{-lvl}", "path": f"silence/room_{color}_{-lvl}.wav",
                 "kind": "silence", "render": "sox_noise", "source": "sox", "color": color,
                 "level_dbfs": lvl, "family": "silence", "split": sp, "len": 10.0})

    # shared recordings, used in place (not rendered)
    sh = args.shared
    ae = os.path.join(sh, "data", "audio-examples")
    import csv
    if os.path.isfile(os.path.join(ae, "tempo.csv")):
        for row in csv.DictReader(open(os.path.join(ae, "tempo.csv"), encoding="utf-8")):
            bpm = float(row["tempo_bpm"]) if row["tempo_bpm"] else None
            it = {"id": "shared/" + row["file"], "abs_path": os.path.join(ae, row["file"]), "kind": "music",
                  "render": None, "source": "shared/audio-examples", "family": "shared:" + row["file"],
                  "split": "heldout", "genre": row["genre"], "licence": row["licence"], "meter": row["meter"] or None,
                  "duration_s": float(row["duration_s"]), "onset_s": 0.0, "offset_s": float(row["duration_s"])}
            if bpm:
                it["tempo_map"] = [[0.0, bpm]]
            items.append(it)
    sp_dir = os.path.join(sh, "data", "speech")
    shared_speech = []
    if os.path.isdir(sp_dir):
        for f in sorted(os.listdir(sp_dir)):
            if f.endswith((".flac", ".ogg")):
                it = {"id": "shared/speech/" + f, "abs_path": os.path.join(sp_dir, f), "kind": "speech",
                      "render": None, "source": "shared/speech", "family": "shared-speech", "split": "heldout"}
                items.append(it)
                shared_speech.append(it)
    nz_dir = os.path.join(sh, "data", "noise")
    if os.path.isdir(nz_dir):
        for f in sorted(os.listdir(nz_dir)):
            if f.endswith((".flac", ".ogg", ".mp3")):
                items.append({"id": "shared/noise/" + f, "abs_path": os.path.join(nz_dir, f), "kind": "noise",
                              "render": None, "source": "shared/noise", "family": "shared-noise",
                              "split": "heldout"})

    # mixtures, built from items of one split only
    speech_by_split = {"train": [], "heldout": []}
    for it in items:
        if it["kind"] == "speech" and it["render"] in ("espeak",):
            speech_by_split[it["split"]].append(it)
    speech_by_split["heldout"] += shared_speech
    noise_by_split = {"train": [], "heldout": []}
    for it in items:
        if it["kind"] == "noise" and it["render"] in ("sox_noise", "synth") and it["level_dbfs"] >= -30:
            noise_by_split[it["split"]].append(it)
    for it in items:  # shared noise in sox-readable formats
        if it["source"] == "shared/noise" and not it["id"].endswith(".mp3"):
            noise_by_split["heldout"].append(it)

    def comp(it):
        return {"abs": it["abs"] + ".wav"} if it.get("abs") else {"path": it["abs_path"]}

    steady = [m for m in mma_items]
    n_mix = 6 if quick else 60
    kinds = ["speech_over_music", "alone", "music_over_noise", "start_stop"]
    for j in range(n_mix):
        m = steady[(j * 11 + 5) % len(steady)]
        kind = kinds[j % 4]
        r = rng(f"mix{j}")
        spl = m["split"]
        pool_s = speech_by_split[spl] or speech_by_split["train"] or speech_by_split["heldout"]
        pool_n = noise_by_split[spl] or noise_by_split["train"] or noise_by_split["heldout"]
        base = {"kind": "mix", "render": "mix", "source": "mix", "music_item": m["id"], "split": spl,
                "family": m["family"], "style": m["style"], "mix": kind, "music": comp(m), "music_start": 1.0}
        name = m["id"].split("/")[-1]
        if kind == "speech_over_music":
            o = pool_s[r.randrange(len(pool_s))]
            base.update({"music_len": 18.0, "music_dbfs": r.choice([-30, -35]), "other": comp(o),
                         "other_item": o["id"], "other_dbfs": -20})
        elif kind == "alone":
            base.update({"music_len": 18.0, "music_dbfs": r.choice([-30, -40])})
        elif kind == "music_over_noise":
            o = pool_n[r.randrange(len(pool_n))]
            base.update({"music_len": 18.0, "music_dbfs": -20, "other": comp(o), "other_item": o["id"],
                         "other_dbfs": r.choice([-25, -30])})
        else:
            pre = "speech" if j % 8 == 3 else "silence"
            base.update({"music_len": 15.0, "music_dbfs": -20, "pre": pre, "pre_s": 6.0, "post_s": 6.0})
            if pre == "speech":
                o = pool_s[r.randrange(len(pool_s))]
                base.update({"other": comp(o), "other_item": o["id"]})
        base["id"] = f"mix/{kind}_{j:02d}_{name}"
        base["path"] = f"mix/{kind}_{j:02d}_{name}.wav"
        base["depends"] = m["id"]
        add(base)

    # category items (categories.py), after every older item so that those are unchanged
    def tempo_for(s, name):
        r = rng(name)
        return int(round(s["lo"] + (s["hi"] - s["lo"]) * r.uniform(0.15, 0.85)))

    new = categories.plan_categories(args, add, mma_styles(), style_family, tempo_for)
    # start/stop sequences of some of them: silence, 15 s of the music from 1 s in, silence
    by_id = {it["id"]: it for it in new}
    for j, (mid, dbfs) in enumerate(categories.START_STOP_ITEMS, start=60):
        m = by_id.get(mid)
        if not m:
            continue
        name = m["id"].split("/")[-1]
        add({"id": f"mix/start_stop_{j:02d}_{name}", "path": f"mix/start_stop_{j:02d}_{name}.wav", "kind": "mix",
             "render": "mix", "source": "mix", "category": "mix", "music_item": m["id"], "split": m["split"],
             "family": m["family"], "style": m.get("style", m.get("pattern")), "mix": "start_stop",
             "music": comp(m), "music_start": 1.0, "music_len": 15.0, "music_dbfs": dbfs, "pre": "silence",
             "pre_s": 6.0, "post_s": 6.0, "depends": m["id"]})

    only = set(filter(None, (args.only_category or os.environ.get("DANCECRAFT_CORPUS_ONLY", "")).split(",")))
    pat = re.compile(args.only_id) if args.only_id else None
    if only or pat:
        def wanted(it):
            return (not only or category_of(it) in only) and (not pat or pat.search(it["id"]))
        keep = {it["id"] for it in items if it["kind"] != "mix" and wanted(it)}
        items = [it for it in items if it["id"] in keep
                 or (it["kind"] == "mix" and it.get("music_item") in keep and wanted(it))]
    return items


def category_of(it):
    return it.get("category") or categories.default_category(it)


# ---------------------------------------------------------------- execution
def finish_entry(it, meta, corpus):
    e = {k: it[k] for k in ("id", "kind", "source", "split", "family") if k in it}
    e["path"] = it["path"] if it.get("path") else it["abs_path"]
    e["category"] = category_of(it)
    for k in ("style", "groove", "meter", "genre", "licence", "voice", "text", "color", "synth", "level_dbfs",
              "tempo_change", "music_item", "other_item", "mix", "music_dbfs", "other_dbfs", "pattern", "kit",
              "instrument", "syllables", "voices", "people", "appliance", "keep"):
        if k in it:
            e[k] = it[k]
    e.update({k: v for k, v in meta.items() if k not in ("mma_source",)})
    if "duration_s" not in e and it.get("path"):
        e["duration_s"] = round(duration(os.path.join(corpus, it["path"])), 4)
    if "duration_s" not in e and it.get("abs_path"):
        r = subprocess.run(["soxi", "-D", it["abs_path"]], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
        e["duration_s"] = round(float(r.stdout), 4) if r.returncode == 0 and r.stdout.strip() else None
    tm = e.get("tempo_map")
    if e["kind"] in ("speech", "noise", "silence"):
        e["music_type"] = "none"
    if e["kind"] == "music":
        if tm:
            changes = len(tm) > 1
            e.setdefault("tempo_change", "yes" if changes else "none")
            if not changes:
                e["tempo_bpm"] = tm[0][1]
            else:
                e["tempo_bpm"] = tm  # list of (time_s, bpm) segments
            # type by the tempo in force for the longest time
            e["music_type"] = music_type(median_tempo(tm, e.get("offset_s", e["duration_s"])))
        else:
            e["tempo_bpm"] = None
            e["music_type"] = "music"  # music of unknown pace
    return e


def median_tempo(tm, end):
    spans = []
    for i, (t, b) in enumerate(tm):
        t2 = tm[i + 1][0] if i + 1 < len(tm) else end
        spans.append((b, max(0.0, t2 - t)))
    spans.sort()
    total = sum(d for _, d in spans)
    acc = 0.0
    for b, d in spans:
        acc += d
        if acc >= total / 2:
            return b
    return spans[-1][0]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    ap.add_argument("--shared", required=True)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--only-category", default="",
                    help="comma-separated categories to plan and render (also DANCECRAFT_CORPUS_ONLY); "
                         "the manifest then lists only those")
    ap.add_argument("--only-id", default="", help="a regular expression: plan and render only the items whose id "
                                                  "it matches (mixtures also need their music to match)")
    args = ap.parse_args()
    args.out = os.path.abspath(args.out)
    os.makedirs(os.path.join(args.out, "work"), exist_ok=True)
    items = plan(args)
    todo = [it for it in items if it["render"]]
    for it in todo:
        os.makedirs(os.path.dirname(it["abs"]), exist_ok=True)
    lock = threading.Lock()
    state = {"done": 0, "rendered": 0}
    metas = {}

    def work(it):
        wav = it["abs"] + ".wav"
        side = it["abs"] + ".meta.json"
        if os.path.exists(wav) and os.path.exists(side):
            meta = json.load(open(side))
            status = "cached"
        else:
            meta = RENDERERS[it["render"]](Ctx(args.out, args.shared), it)
            os.replace(it["abs"] + ".tmp.wav", wav)
            json.dump(meta, open(side + ".tmp", "w"))
            os.replace(side + ".tmp", side)
            status = "rendered"
        with lock:
            state["done"] += 1
            state["rendered"] += status == "rendered"
            metas[it["id"]] = meta
            print(f"[{state['done']}/{len(todo)}] {status} {it['id']}", file=sys.stderr, flush=True)

    failed = []
    for phase in (0, 1):  # mixtures need their music rendered first
        batch = [it for it in todo if (it["render"] == "mix") == bool(phase)]
        with cf.ThreadPoolExecutor(max_workers=args.jobs) as ex:
            futs = {ex.submit(work, it): it for it in batch}
            for f in cf.as_completed(futs):
                try:
                    f.result()
                except Exception as e:  # keep going, report at the end
                    failed.append(futs[f]["id"])
                    print(f"FAILED {futs[f]['id']}: {e}", file=sys.stderr, flush=True)

    # Felt-beat labels (FELT_BEAT_PER_QUARTER, FELT_BEAT_OPENMSX) on copies: the cached .meta.json sidecars keep the
    # MIDI tempo map. Mixtures read their music's map from here, so they follow.
    for it in items:
        factor, meter = None, None
        if it["render"] == "mma" and it.get("style") in FELT_BEAT_PER_QUARTER:
            factor, meter = FELT_BEAT_PER_QUARTER[it["style"]], "6/8"
        elif it["render"] == "openmsx" and it["id"].split("/")[-1] in FELT_BEAT_OPENMSX:
            factor, meter = FELT_BEAT_OPENMSX[it["id"].split("/")[-1]], "4/4 (dotted eighths of three MIDI quarters)"
        if factor and it["id"] in metas and metas[it["id"]].get("tempo_map"):
            m = dict(metas[it["id"]])
            m["tempo_map"] = [[t, round(b * factor, 4)] for t, b in m["tempo_map"]]
            m["meter"] = meter
            metas[it["id"]] = m

    entries = []
    for it in items:
        if it["render"] and it["id"] not in metas:
            continue
        meta = metas.get(it["id"], {})
        if not it["render"]:  # shared recording: its labels come from the plan
            meta = {k: it[k] for k in ("tempo_map", "onset_s", "offset_s", "duration_s") if k in it}
        if it["render"] == "mix":
            m = metas.get(it["music_item"], {})
            mstart, mlen = it["music_start"], it["music_len"]
            tm = clip_tempo_map(m["tempo_map"], mstart, mstart + mlen) if m.get("tempo_map") else None
            off = 0.0
            if it["mix"] == "start_stop":
                off = it["pre_s"]
                meta = dict(meta, onset_s=off, offset_s=off + mlen)
                if tm:
                    tm = [[round(t + off, 4) if i else 0.0, b] for i, (t, b) in enumerate(tm)]
            else:
                meta = dict(meta, onset_s=0.0, offset_s=mlen)
            meta["has_drums"] = m.get("has_drums")
            if tm:
                meta["tempo_map"] = tm
        e = finish_entry(it, meta, args.out)
        if it["render"] == "mix":
            e["music_type"] = music_type(median_tempo(meta["tempo_map"], e["offset_s"])) if meta.get("tempo_map") else "music"
            if meta.get("tempo_map"):
                tm = meta["tempo_map"]
                e["tempo_bpm"] = tm[0][1] if len(tm) == 1 else tm
        entries.append(e)
    manifest = {"version": VERSION, "sample_rate": RATE, "quick": args.quick,
                "slow_fast_threshold_bpm": SLOW_FAST_BPM,
                "split_rule": "heldout iff crc32(family) % 4 == 0; shared recordings are heldout",
                "items": entries}
    tmp = os.path.join(args.out, "manifest.json.tmp")
    json.dump(manifest, open(tmp, "w"), indent=1)
    os.replace(tmp, os.path.join(args.out, "manifest.json"))
    print_summary(entries)
    print(f"corpus: {len(entries)} items, {state['rendered']} rendered now, manifest {args.out}/manifest.json",
          file=sys.stderr)
    if failed:
        print(f"corpus: {len(failed)} items FAILED: {' '.join(failed)}", file=sys.stderr)
        sys.exit(1)


def print_summary(entries):
    rows = {}
    for e in entries:
        key = (e["kind"], e["split"])
        n, s = rows.get(key, (0, 0.0))
        rows[key] = (n + 1, s + (e.get("duration_s") or 0.0))
    print(f"{'kind':10} {'split':8} {'items':>6} {'minutes':>8}", file=sys.stderr)
    for (k, s), (n, d) in sorted(rows.items()):
        print(f"{k:10} {s:8} {n:6d} {d / 60:8.1f}", file=sys.stderr)
    cats = {}
    for e in entries:
        c = cats.setdefault(e.get("category"), {"train": 0, "heldout": 0})
        c[e["split"]] += 1
    print(f"{'category':12} {'train':>6} {'heldout':>8}", file=sys.stderr)
    for c, v in sorted(cats.items()):
        print(f"{c:12} {v['train']:6d} {v['heldout']:8d}", file=sys.stderr)


if __name__ == "__main__":
    main()
