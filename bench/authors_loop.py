"""The authors' per-step matching loop, rendered faithfully, timed on the benchmark's database.

This is `CodeKNN.search_code_knn` of the QPGesture authors' `GestureKNN.py` (YoungSeng/QPGesture,
codebook/Speech2GestureMatching) with the paper's configuration (wavvq tokens, text, phase:
`use_wavvq=True, use_feature=True, use_phase=True, use_txt=True, use_aud=True`), one iteration
of its `while i < len(clip_test)` loop being one step. It keeps their operations as they wrote
them: a Python loop over the codebook with `np.linalg.norm` for the pose distances; rank sums
from `argsort().argsort()`; per database position a Python loop calling `Levenshtein.distance`
on windows turned into strings with `chr` (their `wavvq_distances(..., mode='combine')`) and
scikit-learn's `paired_distances(..., metric='cosine')` for the text; the per-code minimum kept
in Python lists; phase guidance by `paired_distances` at the join.

What differs, only to run on the same database as the Rust benchmark (bench/README.md):
- Their arrays are (clips × fixed 30 codes); ours are clips of 20-80 codes, so the per-clip
  arrays are Python lists of numpy arrays, indexed as theirs were (`[j][k]`).
- A window is stored as 9 folded symbols; at load time (not timed) it is unfolded into their
  interleaved token pairs (g0, g1, g0, g1, ...), which `wavvq_distances` folds back per call.
- Text contexts are materialised per position from the deduplicated sentences at load time (their
  `context_train[j, k]`); positions without words are skipped, as the Rust matcher skips them.
- The phase of a frame is our 16-number manifold; they assembled the same 16 numbers per frame
  from stored (phase, amplitude) tensors. The per-frame torch conversion is left out.
- Each step starts from the previous code and phase tail the Rust stream had at that step
  (exported), so both match the same inputs from the same state.

Ties: the authors rank with numpy's default argsort, which is not stable, so among equal
distances (Levenshtein distances are small integers: many ties) and equal code counts it orders
codes differently from the Rust matcher (ties to the lower code id); the chosen codes then differ
although both compute the same rule. `--stable` uses a stable argsort to check that they agree.

Usage: python bench/authors_loop.py DIR [--steps 2] [--max-seconds 60] [--stable] [--json OUT]
DIR is what `QPGESTURE_BENCH_EXPORT=DIR cargo bench --bench matching_step` wrote.
"""

import argparse
import json
import os
import time

import numpy as np
import Levenshtein
from sklearn.metrics.pairwise import paired_distances

STEP_SZ = 4  # codes per step (their constant.STEP_SZ)
NUM_AUDIO_FEAT_FRAMES = 9  # symbols per window
CODE_FRAMES = 8
codebook_size = 512
# None: numpy's default (quicksort, not stable), as the authors ran it. --stable sets "stable",
# which breaks ties by code id as the Rust matcher does: a check that both compute the same step.
ARGSORT_KIND = None


def wavvq_distances(ls1, ls2, mode="combine"):
    # As theirs, mode 'combine': token pairs folded g0 * 320 + g1, one character each.
    if mode == "combine":

        def ls2str(ls):
            ls = ls.reshape(-1, 2).transpose()  # (2, NUM_AUDIO_FEAT_FRAMES)
            ls = ls[0] * 320 + ls[1]
            str = "".join([chr(int(i)) for i in ls])
            return str

        ls1_str = ls2str(ls1)
        ls2_str = ls2str(ls2)

        return Levenshtein.distance(ls1_str, ls2_str)
    raise ValueError(mode)


def pairs(windows):
    """Folded symbols (..., W) -> interleaved token pairs (..., 2W)."""
    w = windows.astype(np.int64)
    out = np.empty(w.shape[:-1] + (2 * w.shape[-1],), dtype=np.int64)
    out[..., 0::2] = w // 320
    out[..., 1::2] = w % 320
    return out


class CodeKNN:
    def __init__(self, db):
        codes, clips = db["codes"], db["clips"]
        bounds = np.flatnonzero(np.diff(clips)) + 1
        starts = np.concatenate(([0], bounds))
        ends = np.concatenate((bounds, [len(codes)]))
        wav = pairs(db["audio_windows"])
        sent = db["sentences"]
        emb = db["sentence_embeddings"]
        no_words = np.uint32(0xFFFFFFFF)
        self.code_train = []
        self.wavvq_train_feat = []
        self.context_train = []
        self.has_words = []
        self.phase_train = []
        for s, e in zip(starts, ends):
            self.code_train.append(codes[s:e].astype(np.int64))
            self.wavvq_train_feat.append(wav[s:e])
            words = sent[s:e] != no_words
            ctx = np.zeros((e - s, emb.shape[1]), dtype=np.float32)
            ctx[words] = emb[sent[s:e][words]]
            self.context_train.append(ctx)
            self.has_words.append(words.tolist())
            f0 = int(db["first_frames"][s])
            self.phase_train.append(db["phase"][f0 : f0 + (e - s) * CODE_FRAMES])
        self.n_db_seq = len(self.code_train)
        self.signature = db["signatures"]
        self.all_codes = codes
        self.code_to_signature()
        self.code_to_freq()

    def code_to_signature(self):
        x = self.signature
        self.c2s = {}
        for i in range(codebook_size):
            self.c2s[i] = x[i]

    def code_to_freq(self):
        from collections import Counter

        code = self.all_codes.flatten()
        result = Counter(code)
        result_sorted = sorted(result.items(), key=lambda item: item[1], reverse=True)
        x = []
        y = []
        for d in result_sorted:
            x.append(d[0])
            y.append(d[1])
        y = 1 - np.array(y) / sum(y)
        self.c2f = {}
        for i in range(codebook_size):
            if i in x:
                self.c2f[i] = y[x.index(i)]
            else:
                self.c2f[i] = 1
        self.freq_dist_cands = list(self.c2f.values())

    def search_audio_cands(self, clip_input):
        aud_dist_cands = [1e3] * codebook_size
        aud_index_cands = [[] for _ in range(codebook_size)]
        aux = [[] for _ in range(codebook_size)]
        for j in range(self.n_db_seq):
            k = 0
            n = len(self.code_train[j])
            while k <= n - STEP_SZ:  # positions with a full step after them
                code = self.code_train[j][k]
                audio_sim_score = wavvq_distances(clip_input, self.wavvq_train_feat[j][k], mode="combine")
                if audio_sim_score < aud_dist_cands[code]:
                    aud_dist_cands[code] = audio_sim_score
                    aud_index_cands[code] = self.code_train[j][k : k + STEP_SZ]
                    aux[code] = [j, int(k)]
                k += 1
        return aud_dist_cands, aud_index_cands, aux

    def search_text_cands(self, clip_input):
        txt_dist_cands = [1e3] * codebook_size
        txt_index_cands = [[] for _ in range(codebook_size)]
        aux = [[] for _ in range(codebook_size)]
        for j in range(self.n_db_seq):
            n = len(self.code_train[j])
            for k in range(0, n - STEP_SZ + 1):
                if not self.has_words[j][k]:
                    continue
                code = self.code_train[j][k]
                text_sim_score = paired_distances([clip_input], [self.context_train[j][k]], metric="cosine")[0]
                if text_sim_score < txt_dist_cands[code]:
                    txt_dist_cands[code] = text_sim_score
                    txt_index_cands[code] = self.code_train[j][k : k + STEP_SZ]
                    aux[code] = [j, k]
        return txt_dist_cands, txt_index_cands, aux

    def candidate_phase(self, candidates_index):
        j, k = candidates_index
        candidates_phase = self.phase_train[j][k * CODE_FRAMES : k * CODE_FRAMES + 32]  # (32, 16)
        return candidates_phase[:8], candidates_phase[-8:]

    def step(self, clip_wavvq, clip_context, prev_code, prev_phase, timings):
        """One iteration of their loop (use_phase, use_aud, use_txt); returns the 4 codes and
        whether text won."""
        result = [prev_code]
        result_phase = [prev_phase]
        t0 = time.perf_counter()
        pos_dist_cands = []
        for code in self.c2s.keys():
            if code == result[-1]:  # avoid still in the same code, optical
                pos_dist_cands.append(1e10000)
                continue
            pos_dist_cands.append(np.linalg.norm(self.c2s[result[-1]] - self.c2s[code]))
        pos_score = np.array(pos_dist_cands).argsort(kind=ARGSORT_KIND).argsort(kind=ARGSORT_KIND)
        freq_score = np.array(self.freq_dist_cands).argsort(kind=ARGSORT_KIND).argsort(kind=ARGSORT_KIND)
        pos_score = pos_score + freq_score * 0.05
        t1 = time.perf_counter()

        txt_dist_cands, txt_index_cands, aux_ = self.search_text_cands(clip_context)
        txt_score = np.array(txt_dist_cands).argsort(kind=ARGSORT_KIND).argsort(kind=ARGSORT_KIND)
        combined_score_ = pos_score + txt_score
        combined_sorted_idx_ = np.argsort(combined_score_, kind=ARGSORT_KIND).tolist()
        t2 = time.perf_counter()

        aud_dist_cands, aud_index_cands, aux = self.search_audio_cands(clip_wavvq)
        aud_score = np.array(aud_dist_cands).argsort(kind=ARGSORT_KIND).argsort(kind=ARGSORT_KIND)
        combined_score = pos_score + aud_score
        combined_sorted_idx = np.argsort(combined_score, kind=ARGSORT_KIND).tolist()
        t3 = time.perf_counter()

        tmp_distance = []
        tmp_phase_amp = []
        for index in combined_sorted_idx[:1]:
            phase_amp, tail = self.candidate_phase(aux[index])
            tmp_distance.append(paired_distances([np.concatenate((result_phase[-1][-5:], phase_amp[:3]), axis=0).reshape(-1)], [np.concatenate((result_phase[-1][-3:], phase_amp[:5]), axis=0).reshape(-1)], metric="cosine")[0])
            tmp_phase_amp.append(tail)
        for index in combined_sorted_idx_[:1]:
            phase_amp, tail = self.candidate_phase(aux_[index])
            tmp_distance.append(paired_distances([np.concatenate((result_phase[-1][-5:], phase_amp[:3]), axis=0).reshape(-1)], [np.concatenate((result_phase[-1][-3:], phase_amp[:5]), axis=0).reshape(-1)], metric="cosine")[0])
            tmp_phase_amp.append(tail)
        final_index = tmp_distance.index(min(tmp_distance))
        if final_index in [0]:
            for ii in aud_index_cands[combined_sorted_idx[final_index]]:
                result.append(ii)
        elif final_index in [1]:
            for ii in txt_index_cands[combined_sorted_idx_[final_index - 1]]:
                result.append(ii)
        else:
            raise ValueError("wrong final index")
        result_phase.append(tmp_phase_amp[final_index])
        t4 = time.perf_counter()
        for name, dt in (("pose", t1 - t0), ("text", t2 - t1), ("audio", t3 - t2), ("phase", t4 - t3)):
            timings[name] = timings.get(name, 0.0) + dt
        return [int(c) for c in result[1:]], final_index == 1


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir", help="the folder the Rust benchmark exported to")
    ap.add_argument("--steps", type=int, default=2, help="steps to time (default 2)")
    ap.add_argument("--max-seconds", type=float, default=60.0, help="start no step after this many seconds (default 60)")
    ap.add_argument("--stable", action="store_true", help="stable argsort (ties by code id, as Rust): to check agreement, not the authors' code")
    ap.add_argument("--json", help="also write the timings, the agreement and the ratio to this JSON file")
    args = ap.parse_args()
    global ARGSORT_KIND
    if args.stable:
        ARGSORT_KIND = "stable"

    load = lambda name: np.load(os.path.join(args.dir, name + ".npy"))
    names = ["codes", "clips", "has_step", "audio_windows", "sentences", "sentence_embeddings", "first_frames", "phase", "signatures"]
    t = time.perf_counter()
    db = {n: load(n) for n in names}
    knn = CodeKNN(db)
    print(f"PY   loaded {len(db['codes'])} positions in {knn.n_db_seq} clips, {len(db['sentence_embeddings'])} sentences in {time.perf_counter() - t:.1f} s (not timed)")
    q_audio, q_text, q_prev, q_phase = load("q_audio"), load("q_text"), load("q_prev"), load("q_phase")
    rust_codes, rust_text = load("rust_codes"), load("rust_text_won")

    times, agree, timings = [], 0, {}
    start = time.perf_counter()
    for i in range(args.steps):
        if i > 0 and time.perf_counter() - start > args.max_seconds:
            break
        clip_wavvq = pairs(q_audio[i])  # their test feature: interleaved token pairs
        t = time.perf_counter()
        codes, text_won = knn.step(clip_wavvq, q_text[i], int(q_prev[i]), q_phase[i], timings)
        times.append(time.perf_counter() - t)
        same = codes == rust_codes[i].tolist()
        agree += same
        print(f"PY   step {i}: {times[-1]:.2f} s, codes {codes} ({'text' if text_won else 'audio'}); Rust chose {rust_codes[i].tolist()} ({'text' if rust_text[i] else 'audio'}){'' if same else '  [differ]'}")
    mean = sum(times) / len(times)
    parts = ", ".join(f"{k} {v / len(times):.3f} s" for k, v in timings.items())
    print(f"PY   authors' loop: {len(times)} steps, mean {mean:.2f} s per step ({parts}); same codes as Rust in {agree} of {len(times)}")
    out = {
        "positions": int(len(db["codes"])),
        "clips": knn.n_db_seq,
        "sentences": int(len(db["sentence_embeddings"])),
        "stable_argsort": bool(args.stable),
        "step_seconds": times,
        "mean_seconds": mean,
        "parts_seconds": {k: v / len(times) for k, v in timings.items()},
        "same_codes_as_rust": int(agree),
        "versions": versions(),
    }
    rust_path = os.path.join(args.dir, "rust_timings.json")
    if os.path.exists(rust_path):
        with open(rust_path) as f:
            full = json.load(f)["full"]
        p50, p99 = full["p50_us"] * 1e-6, full["p99_us"] * 1e-6
        out.update(rust_full=full, ratio_p50=mean / p50, ratio_p99=mean / p99)
        print(f"RATIO authors' Python step / Rust step: {mean / p50:,.0f}x against the Rust p50 ({full['p50_us']:.0f} µs), {mean / p99:,.0f}x against its p99 ({full['p99_us']:.0f} µs)")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)
            f.write("\n")


def versions():
    """The versions the timings depend on (scikit-learn's input validation dominates the text pass)."""
    import platform

    import sklearn

    return {"python": platform.python_version(), "numpy": np.__version__, "scikit-learn": sklearn.__version__, "Levenshtein": getattr(Levenshtein, "__version__", "?")}


if __name__ == "__main__":
    main()
