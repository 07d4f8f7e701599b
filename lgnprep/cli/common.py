"""What every command shares: the error wrapper, the runner flags, config resolution and the
"read / wrote / config" lines each command ends with."""

import argparse
import errno
import os
import sys
from pathlib import Path

from lgnprep.config import DATASET_CONFIG, dataset_config, machine_cores
from lgnprep.names import OUTFITS_DIR, SHARDS_DIR
from lgnprep.errors import ConfigError, LgnprepError
from lgnprep.io.safety import no_space
from lgnprep.run.stage import RunnerOptions, parse_shard


#: OSError numbers of a file or folder that cannot be written (or read): one line, not a traceback.
_REFUSED = (errno.EACCES, errno.EPERM, errno.EROFS)


def run_command(parser, argv, prog):
    """Parse ``argv`` and run the chosen command; a user error is one line on stderr, exit 2.

    The folders a command writes into (:func:`writes_into`) are checked before it runs
    (:func:`check_output_folder`). A full disk, or a file that cannot be written once the work
    has begun, is one line too, exit 1: finished items are kept."""
    args = parser.parse_args(argv)
    try:
        for dest in getattr(args, "output_folders", ()):
            if getattr(args, dest) is not None:
                check_output_folder(getattr(args, dest), f"--{dest.replace('_', '-')}")
        return args.run(args) or 0
    except LgnprepError as error:
        message = " ".join(str(error).split())  # one line, whatever the message holds
        print(f"{prog} {args.command}: error: {message}", file=sys.stderr)
        return 2
    except OSError as error:
        if no_space(error):
            where = f" writing {error.filename}" if error.filename else ""
            cause = f"no space left on device{where}"
        elif error.errno in _REFUSED and error.filename:
            cause = f"{error.filename}: {error.strerror.lower()}"
        else:
            raise
        print(f"{prog} {args.command}: error: {cause}; finished items are kept and a rerun resumes", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"{prog} {args.command}: interrupted; finished items are kept and a rerun resumes",
              file=sys.stderr)
        return 130


def writes_into(parser, *dests):
    """Mark the flags ``dests`` (``"out"``) of ``parser``'s command as folders it writes into:
    :func:`run_command` checks each before the command runs."""
    parser.set_defaults(output_folders=dests)


def check_output_folder(path, flag="--out"):
    """Refuse, before any work, an output folder that cannot be written.

    Parameters
    ----------
    path : path
        The folder; it need not exist yet (its nearest existing parent is checked then).
    flag : str
        The flag that named it, for the message.

    Raises
    ------
    LgnprepError
        ``path`` (or the nearest existing path above it) is a file, or a folder that this
        process may not write (read-only file system or permissions).
    """
    path = Path(path)
    existing = path
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    which = "it" if existing == path else f"{existing}, above it,"
    if not existing.is_dir():
        raise LgnprepError(f"{flag} {path}: {which} is a file, not a folder (expected a folder to write into)")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise LgnprepError(f"{flag} {path}: {which} cannot be written (read-only file system or no permission)")


def log(message):
    print(message, flush=True)


def add_config_flag(parser):
    parser.add_argument("--config", type=Path,
                        help=f"config file (default: ./{DATASET_CONFIG} when present, else the built-in defaults)")


def add_outfits_to_shards(parser, shards_help):
    """``[OUTFITS]`` (default outfits/) and ``--out`` (default shards/) of a shard stage."""
    parser.add_argument("outfits", type=Path, nargs="?", default=Path(OUTFITS_DIR),
                        help=f"outfits folder (lgnprep combine; default {OUTFITS_DIR}/)")
    parser.add_argument("--out", type=Path, default=Path(SHARDS_DIR), help=f"{shards_help} (default {SHARDS_DIR}/)")
    writes_into(parser, "out")


def add_runner_flags(parser, seed=True):
    """The flags of every stage that runs items on an executor (defined once, here)."""
    if seed:
        parser.add_argument("--seed", type=int, help="global seed (default: the config's, 0)")
    parser.add_argument("--workers", type=int,
                        help="local worker processes (default: the config's, else the machine's cores)")
    add_threads_flag(parser)
    parser.add_argument("--scheduler", help="Dask scheduler address, e.g. tcp://host:8786")
    parser.add_argument("--local-cluster", action="store_true", help="start a local Dask cluster")
    parser.add_argument("--shard", type=_shard_flag, help="i/n: only shards with index = i mod n (static partitioning)")
    parser.add_argument("--outfits-per-shard", type=int, default=16, help="outfits per shard file (default 16)")
    add_config_flag(parser)


def add_threads_flag(parser):
    parser.add_argument("--threads", type=int,
                        help="threads per worker (default: the config's; 0: the cores shared out among the workers)")


def threads(args, config):
    """Threads per worker: the flag's, else the config's (0: the cores shared out)."""
    return config.threads if getattr(args, "threads", None) is None else args.threads


def _shard_flag(text):
    try:
        return parse_shard(text)
    except LgnprepError as error:
        raise argparse.ArgumentTypeError(str(error))


def resolve(args):
    """``(config, seed, workers)``: the config file's, with the flags applied."""
    config = dataset_config(getattr(args, "config", None))
    seed = config.seed if getattr(args, "seed", None) is None else args.seed
    workers = config.workers if getattr(args, "workers", None) is None else args.workers
    if not 1 <= workers <= 1024:
        raise ConfigError(f"--workers {workers}: outside the allowed range [1, 1024]")
    if getattr(args, "threads", None) is not None and not 0 <= args.threads <= 1024:
        raise ConfigError(f"--threads {args.threads}: outside the allowed range [0, 1024]")
    if getattr(args, "seed", None) is not None and args.seed < 0:
        raise ConfigError(f"--seed {args.seed}: must be 0 or more")
    if hasattr(args, "workers") and args.workers is None:  # the choice, said once
        log(f"workers: {workers} (the config's, else this machine's {machine_cores()} cores; --workers N sets it)")
    return config, seed, workers


def runner_options(args, workers, threads=0):
    """The runner flags as one :class:`~lgnprep.run.stage.RunnerOptions`."""
    return RunnerOptions(workers=workers, scheduler=args.scheduler, local_cluster=args.local_cluster,
                         shard=args.shard, outfits_per_shard=args.outfits_per_shard, threads=threads)


def config_line(config):
    return f"config: {config.source}" + ("" if config.source != "defaults" else " (no lgnprep.yaml here)")


def shards_written(reports):
    """``"N shards written this run"``, and how many are incomplete (an outfit of theirs failed)."""
    incomplete = [r for r in reports if r["failed"]]
    line = f"{len(reports) - len(incomplete)} shards written this run"
    if incomplete:
        failed = sum(len(r["failed"]) for r in incomplete)
        line += (f", {len(incomplete)} incomplete ({failed} outfit{'s' if failed > 1 else ''} failed: "
                 "a rerun redoes them)")
    return line


def report(read, wrote, resolved):
    """The three lines every stage command ends with."""
    log(f"read: {read}")
    log(f"wrote: {wrote}")
    log(f"resolved config: {resolved}")
