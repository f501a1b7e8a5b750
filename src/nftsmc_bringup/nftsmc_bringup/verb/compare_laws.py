"""``nftsmc compare-laws``: every law on both examples; the table of docs/comparison.md."""
import os

from ..api.arguments import positive

NAME = 'compare-laws'
HELP = 'run every law on both examples; table + figures'


def add_arguments(cmd):
    cmd.add_argument('--doc', default=os.path.join('docs', 'comparison.md'),
                     help='markdown file whose comparison section is rewritten')
    cmd.add_argument('--figures', default=os.path.join('docs', 'figures'),
                     help='folder for the figures')
    cmd.add_argument('--duration', type=positive(float), default=10.0,
                     help='simulated seconds')


def main(args):
    from nftsmc_analysis.laws import write_comparison_doc
    write_comparison_doc(args.doc, args.figures, args.duration)
    print(f'wrote the comparison table to {args.doc} and figures to {args.figures}/')
    return 0
