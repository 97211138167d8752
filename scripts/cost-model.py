#!/usr/bin/env python3
"""The exchange cost model: predicted exchange share of a run at many ranks, from one measured run.

    python3 scripts/cost-model.py RESULT.h5 [--photons 1e9] [--ranks 2,64,1024,10000]
                                  [--alpha 8e-6 --beta 1.0e9] [--epoch-photons 0]
                                  [--t-photon S --c-node S] [--reduce segmented|binomial]

RESULT.h5 is a finished 1-rank result of the scene (scripts/bench-scaling.sh writes them). From it:
  t_photon   tracing time per photon: (wall - exchange) / photons
  nodes(n)   the forest's size after n photons: a power law fitted to the second half of /history
  c_node     the root's serial work (decide + broadcast and apply) per node and epoch
and, per epoch e of the settings' schedule (the automatic epochs of run_state.cpp, at least 4 photons per
node of the fitted forest, or fixed ones):
  trace_e    = S_e t_photon / P                    (S_e photons in the epoch, P ranks)
  reduce_e   = (ceil(log2 P) + m_e - 1) (alpha + s / beta), m_e = ceil(104 T_e / s)
               (--reduce segmented, the default: a tree of dense tallies, T_e nodes, sent in segments of
               s = 64 kB that follow one another down the tree, as Open MPI's tuned reduce does for
               messages this large; about 104 T_e / beta + ceil(log2 P) alpha)
             = ceil(log2 P) (alpha + 104 T_e / beta)
               (--reduce binomial: the whole message at every level of the tree, the upper bound)
  serial_e   = c_node T_e                          (the root adds the epoch and decides)
While the root decides, the other ranks trace the next epoch ahead (run.hpp, TracedAhead), so of
serial_e the run loses only the root's own share, serial_e / P, plus whatever is left of serial_e once
the others have traced all of their share of the next epoch (S_e+1 t_photon / P):
  exposed_e  = serial_e / P + (P - 1) / P max(0, serial_e - S_e+1 t_photon / P)
(--no-overlap: exposed_e = serial_e, every other rank waits, as before the look-ahead).
The predicted share is sum(reduce + exposed) / sum(trace + reduce + exposed). It is a model: it assumes
every rank as fast as this machine's cores and a perfect load balance (the chunks give that). alpha and
beta default to this machine's shared memory (bench_reduce); a cluster link has about 2 us and 10 GB/s.
"""
import argparse
import math

import h5py
import numpy as np

FIELDS_BYTES = 13 * 8  # TallyFields::kCount fixed-point fields of 8 bytes per node


def measure_points():
    decade = 1000
    while True:
        for m in (1, 2, 3, 5):
            yield m * decade
        decade *= 10


def next_measure_point(done):
    for p in measure_points():
        if p > done:
            return p


PHOTONS_PER_NODE = 4  # run_state.hpp, kEpochPhotonsPerNode


def epochs(total, epoch_photons, nodes_at):
    """The epoch ends of a run (run_state.cpp's epoch_end), with the fitted forest size."""
    done, out = 0, []
    while done < total:
        if epoch_photons:
            end = min(total, done + epoch_photons)
        else:
            nodes = int(PHOTONS_PER_NODE * nodes_at(done)) if done else 0
            end = min(total, done + max(10000, done // 16, nodes), next_measure_point(done))
        out.append(end)
        done = end
    return out


def fit_nodes(photons, nodes):
    half = len(photons) // 2
    b, log_a = np.polyfit(np.log(photons[half:]), np.log(nodes[half:]), 1)
    return lambda n: math.exp(log_a) * n ** b, b


def reduce_seconds(P, message_bytes, a):
    """The reduce's time over the epochs, for messages of message_bytes (one per epoch) on P ranks."""
    levels = math.ceil(math.log2(P))
    if a.reduce == "binomial":
        return levels * (len(message_bytes) * a.alpha + message_bytes.sum() / a.beta)
    segments = np.ceil(message_bytes / a.segment)
    return ((levels + segments - 1) * (a.alpha + a.segment / a.beta)).sum()


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("result")
    ap.add_argument("--photons", type=float, default=1e9)
    ap.add_argument("--ranks", default="2,64,1024,10000")
    ap.add_argument("--alpha", type=float, default=8e-6, help="reduce latency per tree level, s")
    ap.add_argument("--beta", type=float, default=1.0e9, help="reduce bandwidth, bytes/s")
    ap.add_argument("--reduce", choices=("segmented", "binomial"), default="segmented",
                    help="the reduce's algorithm (segmented: a pipelined tree; binomial: whole messages)")
    ap.add_argument("--segment", type=float, default=65536, help="segment size of the segmented reduce, bytes")
    ap.add_argument("--epoch-photons", type=float, default=0, help="fixed epochs (0: automatic)")
    ap.add_argument("--no-overlap", action="store_true", help="the other ranks wait for the root's decision")
    # A result traced on a busy machine has the right forest but slow timings: take the timings of
    # another (idle) measurement instead.
    ap.add_argument("--t-photon", type=float, default=0, help="tracing time per photon, s (0: from RESULT)")
    ap.add_argument("--c-node", type=float, default=0, help="root's serial work per node and epoch, s (0: from RESULT)")
    a = ap.parse_args()

    with h5py.File(a.result, "r") as f:
        p = f["provenance"].attrs
        photons = np.asarray(f["history/photons"], dtype=float)
        nodes = np.asarray(f["history/nodes"], dtype=float)
        exchange = p["reduce_seconds"] + p["decide_seconds"] + p["broadcast_seconds"]
        t_photon = (p["seconds"] - exchange) / photons[-1]
        c_node = (p["decide_seconds"] + p["broadcast_seconds"]) / nodes.sum()
    t_photon, c_node = a.t_photon or t_photon, a.c_node or c_node
    nodes_at, b = fit_nodes(photons, nodes)
    total = int(a.photons)
    ends = epochs(total, int(a.epoch_photons), nodes_at)
    sizes = np.diff([0] + ends)
    forest = np.array([nodes_at(e) for e in ends])
    print(f"from {a.result}: t_photon {t_photon * 1e6:.3f} us, forest ~ N^{b:.2f} "
          f"({forest[-1]:.3g} nodes at {total:.3g} photons), serial {c_node * 1e9:.1f} ns per node and epoch; "
          f"alpha {a.alpha * 1e6:.1f} us, beta {a.beta / 1e9:.2f} GB/s, {a.reduce} reduce; {len(ends)} epochs "
          f"({'fixed ' + str(int(a.epoch_photons)) if a.epoch_photons else 'automatic'})")
    print(f"{'ranks':>8} {'trace s':>10} {'reduce s':>10} {'exposed s':>10} {'share':>7}  limited by")
    for P in (int(x) for x in a.ranks.split(",")):
        trace = sizes.sum() * t_photon / P
        reduce = reduce_seconds(P, FIELDS_BYTES * forest, a) if P > 1 else 0.0
        serial_e = c_node * forest
        if a.no_overlap or P == 1:
            serial = serial_e.sum()
        else:
            ahead = np.append(sizes[1:], 0) * t_photon / P  # each rank's share of the next epoch
            serial = (serial_e / P + (P - 1) / P * np.maximum(0, serial_e - ahead)).sum()
        share = (reduce + serial) / (trace + reduce + serial)
        limit = "reduce bandwidth (beta)" if reduce > serial else "root's serial decision (c_node)"
        print(f"{P:>8} {trace:>10.3g} {reduce:>10.3g} {serial:>10.3g} {100 * share:>6.1f}%  {limit}")


if __name__ == "__main__":
    main()
