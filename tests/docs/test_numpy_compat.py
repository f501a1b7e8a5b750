"""The code runs on the NumPy Ubuntu Noble gives a stock Jazzy (python3-numpy 1.26) as well
as on the pinned 2.x of the pip path: no name that NumPy 2 introduced is used."""
import ast
import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[2]

# Names NumPy 2.0 (and 2.1-2.3) added to the main namespace (release notes: the array API
# aliases and new functions); using one fails on 1.26 with an AttributeError
NUMPY_2_ONLY = {
    'trapezoid', 'concat', 'isdtype', 'unstack', 'permute_dims', 'matrix_transpose',
    'vecdot', 'matvec', 'vecmat', 'cumulative_sum', 'cumulative_prod', 'pow', 'acos',
    'asin', 'atan', 'acosh', 'asinh', 'atanh', 'atan2', 'bitwise_left_shift',
    'bitwise_right_shift', 'bitwise_invert', 'astype', 'unique_all', 'unique_counts',
    'unique_inverse', 'unique_values', 'long', 'ulong', 'bool'}


def numpy_names(tree):
    """(line, name) of each ``np.NAME`` / ``numpy.NAME`` attribute read in ``tree``."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) \
                and node.value.id in ('np', 'numpy'):
            yield node.lineno, node.attr


def test_no_numpy_2_only_name_is_used():
    found = []
    for path in sorted((ROOT / 'src').rglob('*.py')) + sorted((ROOT / 'benchmarks').rglob('*.py')):
        tree = ast.parse(path.read_text(), str(path))
        found += [f'{path.relative_to(ROOT)}:{line}: np.{name}'
                  for line, name in numpy_names(tree) if name in NUMPY_2_ONLY]
    assert found == []


def test_the_check_finds_such_a_name():
    tree = ast.parse('import numpy as np\narea = np.trapezoid(y, t)\nok = np.trapz\n')
    assert [name for _, name in numpy_names(tree) if name in NUMPY_2_ONLY] == ['trapezoid']
