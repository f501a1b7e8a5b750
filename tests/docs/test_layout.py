"""The tree a newcomer reads: no import cycle in src/, verbs apart from the logic they
share, deferred imports only where a heavy import waits on purpose, benchmarks outside the
packages."""
import ast
import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[2]
SRC = ROOT / 'src'
# what a verb may import when it runs rather than when ``nftsmc`` starts: ROS, matplotlib
# (the analysis) and rosbags (the bag module), so that ``nftsmc simulate`` starts no ROS
DEFERRED = ('rclpy', 'nftsmc_ros', 'nftsmc_analysis.recording', 'nftsmc_analysis.report',
            'nftsmc_analysis.laws', 'nftsmc_recorder.bag', 'nftsmc_bringup.api.monitor',
            'nftsmc_bringup.api.parameters', 'nftsmc_bringup.api.lifecycle',
            'nftsmc_bringup.api.setpoint',
            'nftsmc_bringup.api.tables', 'nftsmc_tuning', 'optuna', 'distributed', 'dask',
            'numba')        # numba: optional (the kernel falls back to numpy without it)


def modules():
    """{dotted module name: path} of every package module under src/."""
    found = {}
    for path in SRC.glob('*/*/**/*.py'):
        parts = path.relative_to(SRC).parts[1:]
        if parts[0] in ('launch', 'test'):
            continue
        names = list(parts[:-1]) + ([] if path.stem == '__init__' else [path.stem])
        found['.'.join(names)] = path
    return found


def imports(name, path):
    """[(imported name, line, at module level, is the statement's module)] of the module
    ``name``, relative imports resolved (a from-import gives its module and each name)."""
    tree = ast.parse(path.read_text())
    top = {id(node) for node in tree.body}
    package = name if path.stem == '__init__' else name.rsplit('.', 1)[0]
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [(alias.name, True) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ''
            if node.level:
                parts = package.split('.')
                parts = parts[:len(parts) - (node.level - 1)]
                base = '.'.join(parts) + ('.' + base if base else '')
            targets = [(base, True)] + [(f'{base}.{alias.name}', False) for alias in node.names]
        else:
            continue
        found += [(target, node.lineno, id(node) in top, module) for target, module in targets]
    return found


def graph():
    known = modules()
    return {name: {target for target, _, _, _ in imports(name, path)
                   if target in known and target != name}
            for name, path in known.items()}


def cycles(edges):
    """The strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in edges[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in edges:
        if v not in index:
            visit(v)
    return found


def test_cycles_finds_a_cycle():
    assert cycles({'a': {'b'}, 'b': {'c'}, 'c': {'a'}, 'd': {'a'}}) == [['a', 'b', 'c']]


def test_src_has_no_import_cycle():
    edges = graph()
    assert len(edges) > 40           # the scan sees the packages' modules
    assert cycles(edges) == []


def test_the_shared_api_imports_no_verb_and_no_verb_imports_another():
    for name, targets in graph().items():
        if name.startswith('nftsmc_bringup.api'):
            assert not any(t.startswith('nftsmc_bringup.verb') or t == 'nftsmc_bringup.cli'
                           for t in targets), name
        if name.startswith('nftsmc_bringup.verb.'):
            assert not any(t.startswith('nftsmc_bringup.verb.') for t in targets), name


def test_function_local_imports_only_defer_heavy_modules():
    local = [(name, target, line) for name, path in modules().items()
             for target, line, top, module in imports(name, path)
             if module and not top and not target.startswith(DEFERRED)]
    assert local == []


def test_benchmarks_live_outside_the_packages():
    assert not [path for path in SRC.rglob('*.py') if 'bench' in path.stem]
    assert sorted(p.stem for p in (ROOT / 'benchmarks').glob('*.py')) == [
        '__init__', 'alloc', 'common', 'dashboard', 'foxglove', 'loop', 'loss', 'pingpong',
        'profile',
        'record', 'sim', 'soak', 'starts', 'tune']


ROS = ('rclpy', 'std_msgs', 'geometry_msgs', 'rosgraph_msgs', 'diagnostic_msgs',
       'lifecycle_msgs', 'rcl_interfaces', 'builtin_interfaces')


def ros_importers():
    """The modules that import ROS at module level, directly or through another module."""
    known = modules()
    direct = {name for name, path in known.items()
              if any(top and target.split('.')[0] in ROS
                     for target, _, top, _ in imports(name, path))}
    edges = {name: {target for target, _, top, _ in imports(name, path)
                    if top and target in known and target != name}
             for name, path in known.items()}
    found, grew = set(direct), True
    while grew:
        more = {name for name, targets in edges.items() if targets & found} - found
        found |= more
        grew = bool(more)
    return found


def test_a_module_that_says_it_is_ros_free_imports_no_ros():
    # the rules (pairings, clocks, acceptance, the twin) are tested without rclpy
    claimed = {name for name, path in modules().items()
               if 'ROS-free' in (ast.get_docstring(ast.parse(path.read_text())) or '')}
    assert {'nftsmc_controller.pairing', 'nftsmc_controller.twin', 'nftsmc_observer.pairing',
            'nftsmc_ros.sampling', 'nftsmc_ros.documents',
            'nftsmc_plant.commands', 'nftsmc_plant.motion', 'nftsmc_plant.run',
            'nftsmc_plant.links', 'nftsmc_ros.names'} <= claimed
    assert sorted(claimed & ros_importers()) == []
