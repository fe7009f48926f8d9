#!/usr/bin/env python3
"""A Ray pool of long-lived `cellc eval --stdin` processes.

Two modes (see README.md beside this file):

  evaluator: read requests (JSON lines) on stdin, farm each to a worker,
      write each reply on stdout as soon as it is back (replies carry the
      request's "id", so `cellc solve --evaluator` matches them):

          cellc solve cell.cell --evaluator \
              "python3 tools/ray/cellc_ray.py serve --workers 4 -- cell.cell"

  batch: evaluate a file of placements and write the replies in the
      file's order:

          python3 tools/ray/cellc_ray.py batch --workers 4 --input p.jsonl \
              -- cell.cell --cell-size 5cm > replies.jsonl

Everything after `--` is passed to `cellc eval --stdin` on every worker.
Each worker (a Ray actor) keeps one `cellc eval --stdin` process for its
whole life, so its priors are computed once and its sensor cache stays warm.
"""

import argparse
import json
import os
import queue
import subprocess
import sys
import threading

import ray


@ray.remote
class Worker:
    """One `cellc eval --stdin` process, fed one request at a time."""

    def __init__(self, cellc, args):
        self.process = subprocess.Popen(
            [cellc, "eval", "--stdin", *args],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
            bufsize=1,
        )

    def evaluate(self, line):
        self.process.stdin.write(line.rstrip("\n") + "\n")
        self.process.stdin.flush()
        reply = self.process.stdout.readline()
        if not reply:
            raise RuntimeError("cellc eval --stdin exited")
        return reply.rstrip("\n")

    def close(self):
        self.process.stdin.close()
        return self.process.wait()


# The protocol's stream: a copy of the original stdout. Whatever Ray or a
# library prints goes to stderr instead, so that it can never be taken for
# a reply.
REPLIES = os.fdopen(os.dup(1), "w", buffering=1)
os.dup2(2, 1)
sys.stdout = sys.stderr


def start(args):
    ray.init(address=args.address, include_dashboard=False, log_to_driver=False)
    cellc = args.cellc or os.environ.get("CELLC", "cellc")
    return [Worker.remote(cellc, args.eval_args) for _ in range(args.workers)]


def serve(args):
    """Requests on stdin, replies on stdout as soon as they are back."""
    workers = start(args)
    free = list(workers)
    pending = {}  # object ref -> worker
    inbox = queue.Queue()

    def read():
        for line in sys.stdin:
            if line.strip():
                inbox.put(line)
        inbox.put(None)

    threading.Thread(target=read, daemon=True).start()
    done = False
    while not done or pending:
        # New requests, as many as there are free workers.
        while free and not done:
            try:
                line = inbox.get(block=not pending)
            except queue.Empty:
                break
            if line is None:
                done = True
                break
            worker = free.pop()
            pending[worker.evaluate.remote(line)] = worker
        if pending:
            ready, _ = ray.wait(list(pending), num_returns=1, timeout=0.005)
            for ref in ready:
                REPLIES.write(ray.get(ref) + "\n")
                REPLIES.flush()
                free.append(pending.pop(ref))
    ray.get([w.close.remote() for w in workers])


def batch(args):
    """A file of placements; replies in the file's order."""
    workers = start(args)
    with open(args.input) as f:
        lines = [l for l in f if l.strip()]
    # Consecutive placements to the same worker: placements that move the
    # same sensor keep its cache warm (docs/scale.md).
    share = -(-len(lines) // len(workers)) if lines else 0
    refs = []
    for k, line in enumerate(lines):
        refs.append(workers[min(k // max(share, 1), len(workers) - 1)].evaluate.remote(line))
    # Each reply as soon as it and those before it are back.
    for ref in refs:
        REPLIES.write(ray.get(ref) + "\n")
        REPLIES.flush()
    ray.get([w.close.remote() for w in workers])


def main():
    argv = sys.argv[1:]
    rest = []
    if "--" in argv:
        k = argv.index("--")
        argv, rest = argv[:k], argv[k + 1 :]
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("mode", choices=["serve", "batch"])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--address", default=None, help="a running Ray cluster (default: a local one)")
    parser.add_argument("--cellc", default=None, help="the cellc binary (default: $CELLC or cellc)")
    parser.add_argument("--input", help="batch: the placements file")
    args = parser.parse_args(argv)
    args.eval_args = rest
    if args.workers < 1:
        parser.error("--workers must be at least 1")
    if not rest:
        parser.error("give the scenario and cellc eval's flags after `--`")
    if args.mode == "batch" and not args.input:
        parser.error("batch needs --input")
    (serve if args.mode == "serve" else batch)(args)


if __name__ == "__main__":
    main()
