"""``tiltrotor bag``: what a bag holds (``info``) and a clean copy of a damaged one (``recover``)."""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from typing import Any

from ..bag.reader import BagContents, BagError, scan_bag, skipped_messages
from ..bag.repair import recover_to
from ..bag.writer import BagExistsError
from .common import CliError, not_empty, print_json


def add_parser(sub: argparse._SubParsersAction) -> None:
    ap = sub.add_parser("bag", help="inspect a bag, or recover what is readable in a damaged one")
    ap.set_defaults(func=lambda args: (ap.print_help(), 0)[1])  # `tiltrotor bag` alone
    bsub = ap.add_subparsers(dest="bag_command", metavar="SUBCOMMAND")
    p_info = bsub.add_parser("info", help="status (ok | truncated | corrupt), chunks, counts")
    p_info.add_argument("bag", help="bag directory (rosbag2 layout) or .mcap file")
    p_info.add_argument("--json", action="store_true", help="print one JSON object")
    p_info.set_defaults(func=run_info)
    p_rec = bsub.add_parser("recover", help="write a clean bag of everything readable in IN to OUT")
    p_rec.add_argument("src", metavar="IN", help="bag directory or .mcap file (cut short, damaged)")
    p_rec.add_argument("out", metavar="OUT", help="bag directory to write (rosbag2 layout)")
    p_rec.add_argument("--overwrite", "--force", dest="force", action="store_true",
                       help="replace OUT if it holds a bag (as sim and fly; --force: the same)")  # fmt: skip
    p_rec.add_argument("--json", action="store_true", help="print one JSON object")
    p_rec.set_defaults(func=run_recover)


def _warn(lines: list[str]) -> None:
    for line in lines:
        print(f"tiltrotor: warning: {line}", file=sys.stderr)


def _lost(skipped: list) -> str:
    n, more = skipped_messages(skipped)
    return f"{n}{' + an unknown number of' if more else ''} messages skipped"


def info(bag: BagContents) -> dict[str, Any]:
    """A JSON-able summary of a scanned bag."""
    counts = Counter(cid for cid, _, _ in bag.messages)
    topics: dict[str, dict[str, Any]] = {}
    for cid, ch in bag.channels.items():
        t = topics.setdefault(ch.topic, {"type": bag.type_of(cid), "messages": 0})
        t["messages"] += counts.get(cid, 0)
    stamps = [t for _, t, _ in bag.messages]
    return {
        "bag": str(bag.path), "status": bag.status, "truncated": bag.truncated,
        "profile": bag.profile, "chunks_read": bag.chunks, "chunks_indexed": bag.indexed_chunks,
        "messages": len(bag.messages),
        "start_ns": min(stamps) if stamps else None, "end_ns": max(stamps) if stamps else None,
        "topics": topics, "skipped": [s.as_dict() for s in bag.skipped],
    }  # fmt: skip


def run_info(args: argparse.Namespace) -> int:
    try:
        bag = scan_bag(args.bag)
    except BagError as exc:
        raise CliError(str(exc)) from None
    s = info(bag)
    if args.json:
        print_json(s)
        return 0
    chunks = f"{s['chunks_read']}" + (
        f" of {s['chunks_indexed']}" if s["chunks_indexed"] is not None else ""
    )
    extra = f"; {_lost(bag.skipped)}" if bag.skipped else ""
    print(
        f"{s['bag']}: status {s['status']}; {chunks} chunks read; {s['messages']} messages{extra}"
    )
    for skip in bag.skipped:
        print(f"  {skip.describe()}")
    for topic, t in sorted(s["topics"].items()):
        print(f"  {topic}  {t['type'] or '(unknown type)'}  {t['messages']}")
    return 0


def run_recover(args: argparse.Namespace) -> int:
    not_empty(args.out, "OUT")
    try:
        r = recover_to(args.src, args.out, overwrite=args.force)
    except BagExistsError:
        raise CliError(
            f"{args.out}: exists and is not empty (pass --overwrite to replace it)"
        ) from None
    except BagError as exc:
        raise CliError(str(exc)) from None
    except OSError as exc:
        raise CliError(
            f"{args.out}: cannot write the recovered bag ({exc.strerror or exc})"
        ) from None
    _warn([f"{args.src}: {s.describe()}" for s in r.skipped])
    _warn([f"{args.src}: {n} messages on {t} left out (not a contract topic of the bag's namespace "
           "with the contract's type)" for t, n in sorted(r.dropped.items())])  # fmt: skip
    total = sum(r.counts.values())
    if args.json:
        print_json({"bag": str(r.path), "source": args.src, "source_status": r.source_status,
                    "messages": total, "counts": r.counts, "dropped": r.dropped,
                    "skipped": [s.as_dict() for s in r.skipped]})  # fmt: skip
        return 0
    why = f": {_lost(r.skipped)}" if r.skipped else ""
    print(f"wrote {r.path}: {total} messages on {sum(1 for n in r.counts.values() if n)} topics "
          f"from {args.src} ({r.source_status}{why})")  # fmt: skip
    return 0
