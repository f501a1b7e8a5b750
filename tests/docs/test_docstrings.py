"""The public API of nftsmc_core and nftsmc_ros is documented in numpydoc style, as
python-control documents its own: every function, class and public method that takes
parameters names each in a ``Parameters`` section, and one that returns a value has a
``Returns`` (or ``Yields``) section.  On purpose, though it makes docstrings the larger
share of a module of one-line functions (nftsmc_ros.interface: about 60 % of its lines)."""
import ast
import importlib
import inspect
import pathlib
import re
import textwrap

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
PACKAGES = ('nftsmc_core', 'nftsmc_ros')

# an entry of a Parameters section: ``name :`` or ``name, other :`` at the start of a line
_ENTRY = re.compile(r'^(\*{0,2}[A-Za-z_]\w*(?:\s*,\s*\*{0,2}[A-Za-z_]\w*)*)\s+:(?:\s|$)')


def module_names():
    """The dotted name of every module of the two packages."""
    names = []
    for package in PACKAGES:
        for path in sorted((ROOT / 'src' / package / package).glob('*.py')):
            names.append(package if path.stem == '__init__' else f'{package}.{path.stem}')
    return names


def sections(doc):
    """{title: [lines]} of the numpydoc sections of ``doc`` (a title line, then a line of
    as many dashes)."""
    lines = inspect.cleandoc(doc or '').splitlines()
    found, title, i = {}, None, 0
    while i < len(lines):
        line = lines[i].strip()
        below = lines[i + 1].strip() if i + 1 < len(lines) else ''
        if line and below and set(below) == {'-'} and len(below) == len(line):
            title = line
            found[title] = []
            i += 2
            continue
        if title is not None:
            found[title].append(lines[i])
        i += 1
    return found


def documented_parameters(doc):
    """The names the ``Parameters`` section of ``doc`` documents (``*args`` as ``*args``),
    or None without one."""
    entries = sections(doc).get('Parameters')
    if entries is None:
        return None
    names = set()
    for line in entries:
        match = _ENTRY.match(line)
        if match:
            names.update(name.strip() for name in match.group(1).split(','))
    return names


def signature_parameters(obj):
    """The parameters of ``obj``'s signature other than self/cls, ``*args`` and ``**kwargs``
    spelled so."""
    names = []
    for parameter in inspect.signature(obj).parameters.values():
        if parameter.name in ('self', 'cls'):
            continue
        prefix = {parameter.VAR_POSITIONAL: '*', parameter.VAR_KEYWORD: '**'}.get(
            parameter.kind, '')
        names.append(prefix + parameter.name)
    return names


def returns_a_value(function):
    """True if the body of ``function`` (not of a function nested in it) has a ``return
    <expr>`` other than ``return None``, or a ``yield``."""
    tree = ast.parse(textwrap.dedent(inspect.getsource(inspect.unwrap(function))))
    definition = tree.body[0]
    pending = list(definition.body)
    while pending:
        node = pending.pop()
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda, ast.ClassDef)):
            continue
        if isinstance(node, ast.Return) and node.value is not None and not (
                isinstance(node.value, ast.Constant) and node.value.value is None):
            return True
        if isinstance(node, (ast.Yield, ast.YieldFrom)):
            return True
        pending.extend(ast.iter_child_nodes(node))
    return False


def problems(obj, function=None):
    """What the docstring of ``obj`` lacks: a ``Parameters`` section naming each parameter
    of ``obj``'s signature, and for a function (``function``: the function whose body is
    read, default ``obj``) that returns a value a ``Returns`` or ``Yields`` section."""
    doc = obj.__doc__            # not inspect.getdoc: a class must not borrow its base's
    found = []
    wanted = signature_parameters(obj)
    if wanted:
        documented = documented_parameters(doc)
        if documented is None:
            found.append('no Parameters section')
        else:
            found += [f'parameter {name} not documented' for name in wanted
                      if name not in documented]
    if not inspect.isclass(obj) and returns_a_value(function or obj):
        if not {'Returns', 'Yields'} & set(sections(doc)):
            found.append('returns a value but has no Returns or Yields section')
    return found


def is_namedtuple(obj):
    return inspect.isclass(obj) and issubclass(obj, tuple) and hasattr(obj, '_fields')


def public_api():
    """(id, object) of every function and class in an ``__all__`` of the two packages and of
    every public method such a class defines itself; constants and namedtuples are left out."""
    found = []
    for module_name in module_names():
        module = importlib.import_module(module_name)
        for name in getattr(module, '__all__', ()):
            obj = getattr(module, name)
            if inspect.isfunction(inspect.unwrap(obj)):
                found.append((f'{module_name}.{name}', obj))
            elif inspect.isclass(obj) and not is_namedtuple(obj):
                found.append((f'{module_name}.{name}', obj))
                for attribute, value in vars(obj).items():
                    if attribute.startswith('_'):
                        continue
                    if isinstance(value, (classmethod, staticmethod)):
                        value = value.__func__
                    if inspect.isfunction(value):
                        found.append((f'{module_name}.{name}.{attribute}',
                                      getattr(obj, attribute)))
    return found


API = public_api()


def test_the_api_is_found():
    names = {name for name, _ in API}
    assert {'nftsmc_core.controller.nftsmc_udot', 'nftsmc_core.watchdog.CommandWatchdog.send',
            'nftsmc_ros.loss.InjectedLoss.following', 'nftsmc_ros.cdr.StampedCodec'} <= names
    assert 'nftsmc_ros.documents.Config' not in names           # a namedtuple
    assert 'nftsmc_core.sim.SIGNALS' not in names               # a constant


@pytest.mark.parametrize('name, obj', API, ids=[name for name, _ in API])
def test_numpydoc_sections(name, obj):
    assert problems(obj) == [], f'{name}: ' + '; '.join(problems(obj))


# --- the checker itself -----------------------------------------------------------------------

def undocumented(a, *rest, scale=1.0, **options):
    """Scale ``a``; nothing in sections."""
    return a * scale


def documented(a, *rest, scale=1.0, **options):
    """Scale ``a``.

    Parameters
    ----------
    a : float
        The value.
    *rest : tuple
        Ignored.
    scale : float, optional
        The factor, 1.0 by default.
    **options : dict
        Ignored.

    Returns
    -------
    float
        ``a * scale``.
    """
    return a * scale


def test_the_checker_fails_on_a_function_without_sections():
    assert problems(undocumented) == ['no Parameters section',
                                      'returns a value but has no Returns or Yields section']


def test_the_checker_names_a_parameter_left_out_and_passes_a_complete_docstring():
    assert problems(documented) == []

    def partly(a, scale=1.0):
        """Scale ``a``.

        Parameters
        ----------
        a : float
            The value.
            scale : an indented line is text, not an entry
        """
        if a:
            return None
        return

    assert problems(partly) == ['parameter scale not documented']
