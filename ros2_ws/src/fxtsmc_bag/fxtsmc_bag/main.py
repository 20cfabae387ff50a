"""`ros2 bag` verbs record, play, info, reindex, with rosbag2's flags (the subset used here).

`add_command(commands)` plugs `bag` into the project's `ros2` parser; `main()` runs it alone
(`python -m fxtsmc_bag ...`). Handlers return None/0, an exit code, or an error string
(printed to stderr with exit code 1), as ros2cli verbs do; a refused argument is argparse's
usage error (exit code 2), as rosbag2's validators make it.
"""

from __future__ import annotations

import argparse
import datetime
import functools
import math
import re
import sys
from pathlib import Path

from fxtsmc_bag import COMMAND_HELP
from fxtsmc_bag.info import info_text
from fxtsmc_bag.layout import LayoutError, qos_overrides
from fxtsmc_bag.reindex import reindex
from fxtsmc_bag.storage import CHUNK_BYTES, BagError, open_bag


def _guarded(handler):
    """The handler, with bag and file problems turned into an error message (exit code 1)."""
    @functools.wraps(handler)
    def guarded(args):
        try:
            return handler(args)
        except (BagError, LayoutError) as error:
            return str(error)
        except OSError as error:
            return f"{error.filename or 'bag'}: {error.strerror or error}"
    return guarded


def _float_type(zero_allowed: bool):
    """rosbag2's check_not_negative_float (zero allowed) or check_positive_float, refusing NaN
    and inf too."""
    valid = ">= 0.0" if zero_allowed else "> 0.0"

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text} is not the valid type (float)") from None
        if not (math.isfinite(value) and (value >= 0.0 if zero_allowed else value > 0.0)):
            raise argparse.ArgumentTypeError(f"{text} is not in the valid range ({valid}, finite)")
        return value
    return parse


_positive, _not_negative = _float_type(False), _float_type(True)


def _not_negative_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text} is not the valid type (int)") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"{text} is not in the valid range (>= 0)")
    return value


def _regex(text: str) -> str:
    try:
        re.compile(text)
    except re.error as error:
        raise argparse.ArgumentTypeError(f"{text!r} is not a regular expression: {error}") from None
    return text


def _record(args) -> int | str:
    if args.storage != "mcap":
        return f"Storage '{args.storage}' is not available here; use -s mcap."
    topics = tuple(args.topics) + tuple(args.topics_option or ())
    if not (args.all or topics or args.regex):
        return "Need to specify one of the options: --all, --regex, --topics, or topic names."
    from fxtsmc_bag.recorder import TopicSelection, record

    folder = args.output or datetime.datetime.now().strftime("rosbag2_%Y_%m_%d-%H_%M_%S")
    selection = TopicSelection(names=topics, all=args.all, regex=args.regex or "",
                               exclude_regex=args.exclude_regex or "",
                               include_hidden=args.include_hidden_topics)
    return record(folder, selection, polling_interval_s=args.polling_interval / 1000.0,
                  chunk_bytes=args.max_cache_size)


def _play(args) -> int | str:
    from fxtsmc_bag.player import DEFAULT_CLOCK_HZ, PlayOptions, play

    options = PlayOptions(rate=args.rate, topics=tuple(args.topics or ()), loop=args.loop,
                          clock_hz=(DEFAULT_CLOCK_HZ if args.clock == -1 else args.clock or 0.0),
                          start_offset_s=args.start_offset, delay_s=args.delay,
                          wait_for_subscribers_s=args.wait_for_subscribers,
                          qos_overrides=_qos_overrides(args.qos_profile_overrides_path),
                          **({} if args.wait_for_all_acked is None
                             else {"wait_for_all_acked_ms": args.wait_for_all_acked}))
    return play(open_bag(args.bag_path), options)


def _qos_overrides(path: str | None) -> dict:
    """--qos-profile-overrides-path's profiles ({} without it); an unreadable or invalid file is
    the handler's error (_guarded)."""
    if path is None:
        return {}
    try:
        text = Path(path).read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise LayoutError(f"{path}: not a text file") from None
    return qos_overrides(text, path)


def _info(args) -> None:
    sys.stdout.write(info_text(open_bag(args.bag_path)))


def _reindex(args) -> None:
    print(reindex(args.bag_path))


def add_command(commands) -> None:
    """The `bag` command group with its verbs, on an argparse sub-parsers object."""
    parser = commands.add_parser("bag", help=COMMAND_HELP, description=COMMAND_HELP)
    parser.set_defaults(command_parser=parser)
    verbs = parser.add_subparsers(title="Commands", metavar="")
    parser.epilog = "Call `ros2 bag <command> -h` for more detailed usage."

    record = verbs.add_parser("record", help="Record ROS data to a bag",
                              description="Record ROS data to a bag")
    record.add_argument("topics", nargs="*", default=[], metavar="TOPIC",
                        help="List of topics to record.")
    record.add_argument("--topics", dest="topics_option", nargs="+", metavar="TOPIC",
                        help="List of topics to record (same as the positional list).")
    record.add_argument("-a", "--all", action="store_true",
                        help="Record all topics, including ones that appear later.")
    record.add_argument("-e", "--regex", type=_regex, help="Record only topics matching this regular expression.")
    record.add_argument("-x", "--exclude-regex", type=_regex,
                        help="Exclude topics matching this regular expression.")
    record.add_argument("--include-hidden-topics", action="store_true",
                        help="Also record hidden topics (a name segment starting with '_').")
    record.add_argument("-o", "--output", help="Destination folder of the bag "
                        "(default rosbag2_YYYY_MM_DD-HH_MM_SS); must not exist.")
    record.add_argument("-s", "--storage", default="mcap", help="Storage identifier (only mcap).")
    record.add_argument("--max-cache-size", type=_not_negative_int, default=CHUNK_BYTES, metavar="BYTES",
                        help="Bytes of messages held in memory (the open MCAP chunk) before "
                             "they are written; what a crash can lose (default %(default)s).")
    record.add_argument("--polling-interval", type=_not_negative_int, default=100, metavar="MS",
                        help="Discovery period for new topics in ms (default %(default)s).")
    record.set_defaults(handler=_guarded(_record))

    play = verbs.add_parser("play", help="Play back ROS data from a bag",
                            description="Play back ROS data from a bag")
    play.add_argument("bag_path", help="Bag folder (or .mcap file) to play.")
    play.add_argument("-s", "--storage", default="mcap", help="Storage identifier (only mcap).")
    play.add_argument("-r", "--rate", type=_positive, default=1.0, help="Rate at which to play back.")
    play.add_argument("--topics", nargs="+", metavar="TOPIC", help="Topics to replay.")
    play.add_argument("-l", "--loop", action="store_true", help="Enable loop playback.")
    play.add_argument("--clock", type=_positive, nargs="?", const=-1, default=0, metavar="HZ",
                      help="Publish /clock at HZ (40 if no value) with the playback time.")
    play.add_argument("--start-offset", type=_not_negative, default=0.0, metavar="S",
                      help="Start playback this many seconds into the bag.")
    play.add_argument("-d", "--delay", type=_not_negative, default=0.0, metavar="S",
                      help="Sleep this long after creating publishers, before playing.")
    play.add_argument("--wait-for-subscribers", type=_not_negative, default=0.0, metavar="S",
                      help="(fxtsmc extension) Before the delay, wait up to S seconds until "
                           "every played topic has a matched subscription, then 0.5 s for the "
                           "subscriptions to match back.")
    play.add_argument("--wait-for-all-acked", type=_not_negative_int, metavar="MS",
                      help="After the last message, wait up to MS milliseconds per reliable topic until its "
                           "subscribers have acknowledged everything; 0: until they have (1000 here unless "
                           "given; rosbag2 does not wait unless given).")
    play.add_argument("--qos-profile-overrides-path", metavar="FILE",
                      help="Path to a yaml file defining overrides of the QoS profile for specific topics.")
    play.set_defaults(handler=_guarded(_play))

    info = verbs.add_parser("info", help="Print information about a bag to the screen",
                            description="Print information about a bag to the screen")
    info.add_argument("bag_path", help="Bag folder (or .mcap file) to describe.")
    info.add_argument("-s", "--storage", default="mcap", help="Storage identifier (only mcap).")
    info.set_defaults(handler=_guarded(_info))

    reindex = verbs.add_parser("reindex", help="Reconstruct metadata file for a bag",
                               description="Reconstruct metadata.yaml (and repair unfinished "
                                           "MCAP files) for a bag")
    reindex.add_argument("bag_path", help="Bag folder to reindex.")
    reindex.add_argument("-s", "--storage", default="mcap", help="Storage identifier (only mcap).")
    reindex.set_defaults(handler=_guarded(_reindex))


def main(argv: list[str] | None = None) -> int | str | None:
    parser = argparse.ArgumentParser(prog="ros2")
    add_command(parser.add_subparsers(dest="_command"))
    args = parser.parse_args(["bag", *(sys.argv[1:] if argv is None else argv)])
    if getattr(args, "handler", None) is None:
        args.command_parser.print_help()
        return 0
    try:
        return args.handler(args)
    except KeyboardInterrupt:
        return 130
