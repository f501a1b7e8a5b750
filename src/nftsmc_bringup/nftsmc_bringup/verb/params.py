"""``nftsmc params``: the parameter table (markdown), generated from the schema."""
from nftsmc_analysis.markdown import update_file
from nftsmc_core import params as schema

NAME = 'params'
HELP = 'print the parameter table (markdown)'


def add_arguments(cmd):
    cmd.add_argument('--update', metavar='FILE',
                     help="rewrite the table's section of FILE (e.g. docs/parameters.md) "
                          'instead')


def main(args):
    if args.update:
        update_file(args.update, 'params', schema.markdown_table(), 'Parameters')
    else:
        print(schema.markdown_table())
    return 0
