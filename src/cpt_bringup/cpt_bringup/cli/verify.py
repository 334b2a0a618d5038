"""`cpt verify`: Source-Verification of one image, or the labelled synthetic evaluation (--eval)."""

from __future__ import annotations

import json
import sys
from collections.abc import Iterable, Iterator
from dataclasses import replace
from pathlib import Path

import numpy as np

from cpt_mission.errors import CptError

COMMAND = "verify"
HELP = "fuzzy colour Source-Verification of an image (or --eval: score it on a generated labelled set)"
DESCRIPTION = (
    "cpt verify IMAGE: segments the source pattern colour with fuzzy reasoning (Li et al. Sec. V) and "
    "prints the verdict (verified, confidence, matched_fraction, blob fields); --mask writes the mask PNG. "
    "cpt verify BAG.mcap: the same for every sensor_msgs/Image on --topic (one JSON line per frame with --json). "
    "cpt verify --eval: renders a labelled set (source / plume-only / empty, varied range, turbidity, "
    "lighting) with the cpt_sim camera model and scores the fuzzy verdict and a crisp HSV inRange "
    "baseline: accuracy, precision, recall, mask IoU."
)

BAG_SUFFIXES = (".mcap",)


def add_arguments(p):
    p.add_argument("input", nargs="?", metavar="IMAGE|BAG", help="image file (PNG, JPEG, ...) or a bag")
    p.add_argument("--pattern", metavar="R,G,B", help="source pattern colour as seen in air (default 255,0,170)")
    p.add_argument("--space", choices=("hsv", "rgb", "lab"), help="colour space of the matching (default hsv)")
    p.add_argument("--no-correct", action="store_true", help="match the raw colours (no underwater colour restoration)")
    p.add_argument("--require-plume", action="store_true", help="also require a dye plume touching the source blob")
    p.add_argument("--mask", metavar="OUT.png", help="write the source mask (mono8, 0/255)")
    p.add_argument("--topic", default="/camera/image_raw", help="image topic in a bag (default /camera/image_raw)")
    p.add_argument("--eval", action="store_true", help="score on a generated labelled set instead of an input")
    p.add_argument("--n", type=int, default=300, help="frames in the --eval set (default 300)")
    p.add_argument("--seed", type=int, default=0, help="seed of the --eval set (default 0)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def _pattern(text: str | None) -> tuple[int, int, int] | None:
    if text is None:
        return None
    try:
        rgb = tuple(int(v) for v in text.split(","))
    except ValueError:
        raise CptError(f"--pattern must be R,G,B integers, got {text!r}") from None
    if len(rgb) != 3 or not all(0 <= v <= 255 for v in rgb):
        raise CptError(f"--pattern must be three integers 0-255, got {text!r}")
    return rgb


def _params(args):
    from cpt_vision.core.verify import VerifyParams

    vp = VerifyParams(require_plume=args.require_plume)
    src = vp.source
    rgb = _pattern(args.pattern)
    if rgb is not None:
        src = replace(src, pattern_rgb=rgb)
    if args.space:
        src = replace(src, space=args.space, terms=None)
    if args.no_correct:
        src = replace(src, correct="none")
        vp = replace(vp, plume=replace(vp.plume, correct="none"))
    return replace(vp, source=src)


def read_image(path: Path) -> np.ndarray:
    """RGB uint8 H×W×3 from an image file; CptError if it is missing or not an image."""
    import cv2

    from cpt_mission.files import NotAFile, open_regular

    try:
        open_regular(path).close()  # cv2.imread would block on a FIFO and say nothing of a folder
    except NotAFile as exc:
        raise CptError(f"{path} is {exc.kind}, not an image file") from None
    except FileNotFoundError:
        raise CptError(f"no such image: {path}") from None
    except OSError as exc:
        raise CptError(f"cannot read {path}: {exc.strerror or exc}") from None
    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise CptError(f"cannot read {path} as an image")
    return np.ascontiguousarray(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))


def bag_frames(path: Path, topic: str) -> Iterator[tuple[float, np.ndarray | Exception]]:
    """(log time s, RGB frame) of the sensor_msgs/Image messages on ``topic``; a message that does
    not decode, or is not a valid image, gives its error instead of a frame (the others still count)."""
    from cpt_bag.errors import BagError
    from cpt_bag.reader import BagReader, topic_list
    from cpt_vision.core.image import ImageError, rgb_from_buffer

    try:
        reader = BagReader(path)
        if topic not in reader.topics:
            raise CptError(f"{path}: no topic {topic[:80]} (topics: {topic_list(sorted(reader.topics)) or 'none'})")
        decode = reader.decoder(topic)
        for bm in reader.messages([topic]):
            try:
                msg = decode(bm.data)
                frame = rgb_from_buffer(msg.data, msg.height, msg.width, msg.encoding, msg.step)
            except ImageError as exc:
                frame = exc
            except Exception as exc:  # noqa: BLE001 - undecodable CDR: this frame only
                frame = ImageError(f"message cannot be decoded as {reader.topics[topic].type} "
                                   f"({(str(exc).splitlines() or [type(exc).__name__])[0][:120]})")
            yield bm.log_time / 1e9, frame
    except BagError as exc:
        raise CptError(str(exc)) from None
    if reader.damage():
        print(f"cpt verify: warning: damaged bag: {reader.damage()}", file=sys.stderr)


def verify_frames(frames: Iterable[tuple[float, np.ndarray | Exception]], params) -> Iterator[dict]:
    """Verdict dicts of a stream of (time s, RGB frame); a bad frame yields a warning entry instead of stopping."""
    from cpt_vision.core.image import ImageError
    from cpt_vision.core.verify import verify

    for i, (t, frame) in enumerate(frames):
        try:
            if isinstance(frame, Exception):
                raise frame
            yield {"frame": i, "t": round(t, 6), **verify(frame, params).as_dict()}
        except ImageError as exc:
            yield {"frame": i, "t": round(t, 6), "warning": str(exc)}


def _run_bag(args) -> int:
    results = []
    for r in verify_frames(bag_frames(Path(args.input), args.topic), _params(args)):
        results.append(r)
        if args.json:
            print(json.dumps(r))
        elif "warning" in r:
            print(f"  frame {r['frame']} (t {r['t']:.3f} s): warning: {r['warning']}", file=sys.stderr)
    good = [r for r in results if "warning" not in r]
    if not args.json:
        n_ver = sum(r["verified"] for r in good)
        best = max(good, key=lambda r: r["confidence"], default=None)
        print(f"{args.input}: {len(results)} frames on {args.topic}, {n_ver} verified, "
              f"{len(results) - len(good)} unreadable"
              + (f"; best confidence {best['confidence']:.3f} at t {best['t']:.3f} s" if best else ""))
    return 0


def _run_image(args) -> int:
    import cv2

    from cpt_vision.core.image import ImageError
    from cpt_vision.core.verify import verify

    image = read_image(Path(args.input))
    try:
        verdict = verify(image, _params(args))
    except ImageError as exc:
        raise CptError(f"{args.input}: {exc}") from None
    if args.mask and not cv2.imwrite(str(args.mask), verdict.mask):
        raise CptError(f"cannot write the mask to {args.mask}")
    out = verdict.as_dict()
    if args.json:
        print(json.dumps(out))
    else:
        print(f"{args.input}: {'VERIFIED' if out['verified'] else 'not verified'}  confidence {out['confidence']:.3f}  "
              f"matched {100 * out['matched_fraction']:.2f} %  blob {out['blob_area_px']} px at "
              f"({out['blob_u']}, {out['blob_v']})")
    return 0


def _run_eval(args) -> int:
    from cpt_bringup.cli._common import check_seed
    from cpt_vision.core.evaluate import EvalSpec, evaluate

    if args.n < 1:
        raise CptError("--n must be at least 1")
    check_seed(args.seed)

    def progress(i: int, n: int) -> None:
        if not args.json and sys.stderr.isatty():
            print(f"\r  frame {i}/{n}", end="" if i < n else "\n", file=sys.stderr, flush=True)

    res = evaluate(EvalSpec(n=args.n, seed=args.seed), _params(args), progress=progress)
    if args.json:
        print(json.dumps({k: (round(v, 4) if isinstance(v, float) else v) for k, v in res.items()}))
        return 0
    print(f"cpt verify --eval: {res['n']} frames ({res['n_source']} with the source), seed {res['seed']}")
    print(f"  {'method':34s} {'accuracy':>9s} {'precision':>9s} {'recall':>7s} {'IoU':>6s}")
    for label, p in (("fuzzy (restored HSV)", ""), ("crisp HSV inRange (restored)", "baseline_"),
                     ("crisp HSV inRange (raw)", "baseline_raw_")):
        print(f"  {label:34s} {res[p + 'accuracy']:9.3f} {res[p + 'precision']:9.3f} {res[p + 'recall']:7.3f} "
              f"{res[p + 'iou']:6.3f}")
    return 0


def run(args) -> int:
    from cpt_bringup.cli._common import output_file

    if args.mask:
        args.mask = output_file("--mask", args.mask, (".png",))
    if args.eval:
        return _run_eval(args)
    if not args.input:
        raise CptError("give an IMAGE (or a bag), or --eval")
    path = Path(args.input)
    if path.suffix.lower() in BAG_SUFFIXES:
        return _run_bag(args)
    return _run_image(args)
