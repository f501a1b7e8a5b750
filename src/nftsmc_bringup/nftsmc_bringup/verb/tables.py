"""``nftsmc tables``: the docs' generated tables (markdown): parameters from the schema,
topics and nodes from the topic contract."""
from nftsmc_analysis.markdown import update_file

NAME = 'tables'
HELP = 'print a generated docs table (parameters, topics, nodes), or rewrite it in a file'


def add_arguments(cmd):
    cmd.add_argument('table', choices=('nodes', 'parameters', 'topics'), help='which table')
    cmd.add_argument('--update', metavar='FILE',
                     help="rewrite the table's section of FILE (docs/parameters.md: "
                          'parameters; docs/nodes.md: topics and nodes; README.md: nodes) '
                          'instead')


def main(args):
    # here, not at import: the topics' tables import rclpy, the other verbs need not
    from ..api.tables import TABLES
    generate, marker, title = TABLES[args.table]
    if args.update:
        update_file(args.update, marker, generate(), title)
    else:
        print(generate())
    return 0
