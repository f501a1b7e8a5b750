"""The ``nftsmc`` command: one entry point for the verbs of the project.

    nftsmc run      [--mode realtime|lockstep] [--duration S] [--composed] [--foxglove]
                    + the scenario
    nftsmc simulate [--example N | --plant MODULE:ATTR] [--law LAW] [--rate HZ]
                    [--duration S] [--params FILE] [--out DIR] [NAME=VALUE ...]
    nftsmc analyze  BAG [--out DIR] [--example N] [--no-reference]   (a recorded run)
    nftsmc compare  BAG [BAG ...] [--out DIR]     (recorded runs side by side)
    nftsmc record   [-o BAG]                      (the recorder node alone)
    nftsmc reindex  BAG                           (rebuild a killed recorder's bag)
    nftsmc compare-laws [--doc FILE] [--figures DIR] [--duration S]
    nftsmc tables   parameters|topics|nodes [--update FILE]   (the docs' tables, markdown)
    nftsmc param    list|get|describe|set|dump NODE ...   (live tuning)
    nftsmc tune     [--example N | --plant MODULE:ATTR] [--trials T] [--seed S] [--out DIR]
                    [--scheduler ADDRESS] [--apply NODE] ...   (robust gains, Optuna + Dask)
    nftsmc dashboard [--host H] [--port P] ...  (live plots and gain controls in a browser)
    nftsmc foxglove [--host H] [--port P] ...   (the live loop in the Foxglove app)

Each verb is a module of :mod:`nftsmc_bringup.verb` (dashboard and foxglove: objects of
:mod:`nftsmc_bringup.verb.executables`).  Bad input prints one line
``nftsmc: error: ...`` on stderr and exits with 2.
"""
import argparse
import sys

from nftsmc_analysis import RecordingError

from .api import CliError
from .api.arguments import Parser
from .verb import (analyze, compare, compare_laws, lifecycle, param, record, reindex, run,
                   setpoint, simulate, tables, tune)
from .verb.executables import dashboard, foxglove

__all__ = ['main', 'build_parser', 'VERBS']

VERBS = (run, simulate, analyze, compare, record, reindex, compare_laws, tables, param,
         lifecycle, setpoint, tune, dashboard, foxglove)


def build_parser():
    """The argument parser of ``nftsmc`` (every verb)."""
    parser = Parser(prog='nftsmc', description='NFTSMC + TSM disturbance observer stack.')
    commands = parser.add_subparsers(dest='verb', required=True, parser_class=Parser)
    for verb in VERBS:
        cmd = commands.add_parser(verb.NAME, help=verb.HELP)
        verb.add_arguments(cmd)
        cmd.set_defaults(run=verb.main)
    return parser


def main(argv=None):
    """Console entry point; returns the exit status."""
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        passed = {verb.NAME: verb for verb in VERBS if getattr(verb, 'PASS_THROUGH', False)}
        if argv and argv[0] in passed:
            # a verb that hands every argument to an executable which checks them itself
            return passed[argv[0]].main(argparse.Namespace(args=argv[1:]))
        args = build_parser().parse_args(argv)
        return args.run(args)
    except (CliError, RecordingError) as exc:
        print(f'nftsmc: error: {exc}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print('nftsmc: interrupted', file=sys.stderr)
        return 130
    except OSError as exc:          # an output that cannot be written: say which, no trace
        where = f'{exc.filename}: ' if exc.filename else ''
        print(f'nftsmc: error: {where}{exc.strerror or exc}', file=sys.stderr)
        return 1


if __name__ == '__main__':
    sys.exit(main())
