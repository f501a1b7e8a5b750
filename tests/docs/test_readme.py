"""The documentation's promises: the README is a short front door naming the two commands,
the parameter table is the schema's, the user-plant example runs, every relative link and
every docs/ reference resolves, and product docs and code carry no development history."""
import json
import pathlib
import re

import numpy as np
import pytest

from nftsmc_core.params import markdown_table

ROOT = pathlib.Path(__file__).resolve().parents[2]
README = ROOT / 'README.md'
DOCS = ROOT / 'docs'
README_MAX_LINES = 230


def product_docs():
    """README.md and every markdown file under docs/."""
    return [README] + sorted(DOCS.rglob('*.md'))


def source_files():
    """The files of src/ that ship: code, docs, parameter files, package manifests."""
    return sorted(path for path in (ROOT / 'src').rglob('*')
                  if path.suffix in ('.py', '.md', '.yaml', '.xml') and path.is_file()
                  and '__pycache__' not in path.parts)


def rel(path):
    return path.relative_to(ROOT).as_posix()


# --- the README as a front door --------------------------------------------------------

def test_readme_is_short():
    lines = README.read_text().count('\n')
    assert lines <= README_MAX_LINES, (
        f'README.md has {lines} lines; keep it a front door (<= {README_MAX_LINES}) and move '
        'the rest into docs/')


def test_readme_commands_exist():
    text = README.read_text()
    for script in ('scripts/run.sh', 'scripts/test.sh'):
        assert f'bash {script}' in text, script
        assert (ROOT / script).is_file(), script
    assert (ROOT / 'scripts' / 'bootstrap.sh').is_file()
    assert 'bash scripts/test.sh' in (ROOT / '.ci' / 'run').read_text()


# --- generated and executable content -----------------------------------------------------

def test_parameter_table_is_generated_from_the_schema():
    text = (DOCS / 'parameters.md').read_text()
    assert text.count('<!-- params:begin -->') == 1 and text.count('<!-- params:end -->') == 1
    section = text.split('<!-- params:begin -->\n', 1)[1].split('\n<!-- params:end -->', 1)[0]
    assert section == markdown_table(), 'run: nftsmc tables parameters --update docs/parameters.md'


def user_plant_example():
    """The ```python block that starts with '# my_plants.py', wherever the docs keep it."""
    found = []
    for path in product_docs():
        found += re.findall(r'```python\n# my_plants.py\n(.*?)```', path.read_text(), re.S)
    assert len(found) == 1, f'expected one my_plants.py example in the docs, found {len(found)}'
    return found[0]


def test_user_plant_example_simulates(tmp_path, monkeypatch):
    from nftsmc_bringup.cli import main
    (tmp_path / 'my_plants.py').write_text(user_plant_example())
    monkeypatch.syspath_prepend(str(tmp_path))
    out = tmp_path / 'out'
    status = main(['simulate', '--plant', 'my_plants:make', '--duration', '3', '--out', str(out)])
    assert status == 0
    metrics = json.loads((out / 'metrics.json').read_text())['metrics']
    assert np.isfinite(metrics['x_final_norm'])
    assert metrics['x_final_norm'] < 0.1          # the law also stabilises a user plant
    assert (out / 'states.png').stat().st_size > 0


# --- links and references -------------------------------------------------------------------

def without_code(text):
    """Markdown text with fenced blocks and inline code spans blanked out (they hold paths of
    files that need not exist, like `benchmarks/`, which are not links)."""
    text = re.sub(r'^```.*?^```', '', text, flags=re.S | re.M)
    text = re.sub(r'^(?: {4}|\t).*$', '', text, flags=re.M)     # indented code blocks
    return re.sub(r'`[^`\n]*`', '', text)


def slug(heading):
    """GitHub's anchor of a markdown heading."""
    text = re.sub(r'[^\w\- ]', '', heading.strip().lower())
    return text.replace(' ', '-')


def anchors(path):
    headings = re.findall(r'^#{1,6} +(.+?) *#*$', re.sub(r'^```.*?^```', '', path.read_text(),
                                                          flags=re.S | re.M), re.M)
    return {slug(heading) for heading in headings}


def relative_links(text):
    """Targets of the inline links and images of markdown ``text`` that are not URLs."""
    targets = re.findall(r'!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+"[^"]*")?\s*\)', without_code(text))
    return [t for t in targets if not re.match(r'[a-z][a-z0-9+.-]*:', t, re.I)]


def test_the_link_checker_sees_links_and_ignores_code():
    text = ('[a](docs/x.md) ![f](figures/y.png) [web](https://example.org) `[c](gone.md)`\n'
            '    [indented](gone.md)\n```\n[fenced](gone.md)\n```\n[t](theory.md#4-the-law "t")\n')
    assert relative_links(text) == ['docs/x.md', 'figures/y.png', 'theory.md#4-the-law']
    assert slug("6. Two messages per sample: the observer's step") == \
        '6-two-messages-per-sample-the-observers-step'
    assert slug('Timing: `bash scripts/bench.sh loop`') == 'timing-bash-scriptsbenchsh-loop'


@pytest.mark.parametrize('doc', product_docs(), ids=rel)
def test_every_relative_link_points_to_an_existing_file_and_heading(doc):
    broken = []
    for target in relative_links(doc.read_text()):
        path, _, anchor = target.partition('#')
        resolved = (doc.parent / path).resolve() if path else doc
        if not resolved.exists():
            broken.append(f'{target}: no such file')
        elif anchor and resolved.suffix == '.md' and anchor not in anchors(resolved):
            broken.append(f'{target}: no heading #{anchor} in {rel(resolved)}')
    assert not broken, f'{rel(doc)}: ' + '; '.join(broken)


THEORY_SECTIONS = {int(n) for n in re.findall(r'^## (\d+)\.', (DOCS / 'theory.md').read_text(),
                                              re.M)}


def test_code_and_docs_cite_documents_and_theory_sections_that_exist():
    missing = []
    for path in source_files() + product_docs():
        text = path.read_text()
        for name in re.findall(r'\bdocs/((?:[\w-]+/)*[\w-]+\.md)\b', text):
            if not (DOCS / name).is_file():
                missing.append(f'{rel(path)}: docs/{name}')
        for number in re.findall(r'\btheory(?:\.md)?\s*§\s*(\d+)', text):
            if int(number) not in THEORY_SECTIONS:
                missing.append(f'{rel(path)}: theory §{number}')
    assert THEORY_SECTIONS >= set(range(1, 8))
    assert not missing, '; '.join(missing)


# --- no development history in product docs and code ------------------------------------------

HISTORY_MARKERS = {
    'a design document the repository lacks': re.compile(r'DESIGN\s*§'),
    'a CI anecdote': re.compile(r'\bCI saw\b', re.I),
    'a commit hash': re.compile(r'\bcommits?\b[\s:#]+(?=[0-9a-f]*[0-9])[0-9a-f]{7,40}\b', re.I),
    'a date': re.compile(r'\b(?:19|20)\d\d-(?:0[1-9]|1[0-2])-(?:0[1-9]|[12]\d|3[01])\b'),
}


def history_markers(text):
    """[(kind, match)] of every history marker in ``text``."""
    return [(kind, m.group(0)) for kind, pattern in HISTORY_MARKERS.items()
            for m in pattern.finditer(text)]


@pytest.mark.parametrize('text, kind', [
    ('see DESIGN §4 for the surface', 'a design document the repository lacks'),
    ('CI saw 3 late samples', 'a CI anecdote'),
    ('fixed in commit 14b4f4b', 'a commit hash'),
    ('as of commit: 6504a2d1c0ffee', 'a commit hash'),
    ('measured on 2026-12-17 on the VM', 'a date'),
])
def test_the_history_check_finds_each_marker(text, kind):
    assert [found for found, _ in history_markers(text)] == [kind]


@pytest.mark.parametrize('text', [
    'docs/theory.md §4: the corrected NFTSMC', 'commit the bag, then reindex', 'commits added',
    'rosbag2_YYYY_MM_DD-HH_MM_SS', 'a 2026 Hz rate, 10-12-17 samples', 'the CI entry point',
])
def test_the_history_check_leaves_product_text_alone(text):
    assert history_markers(text) == []


@pytest.mark.parametrize('area', ['README.md', 'docs', 'src'])
def test_no_history_markers_in_product_docs_and_code(area):
    files = {'README.md': [README], 'docs': sorted(DOCS.rglob('*.md')), 'src': source_files()}
    files = files[area]
    assert files
    found = [f'{rel(path)}: {kind} ({match!r})' for path in files
             for kind, match in history_markers(path.read_text())]
    assert not found, 'history belongs in CHANGELOG.md: ' + '; '.join(found)


# --- the topic contract's tables ------------------------------------------------------------

def generated_section(text, name):
    assert text.count(f'<!-- {name}:begin -->') == 1 and text.count(f'<!-- {name}:end -->') == 1
    return text.split(f'<!-- {name}:begin -->\n', 1)[1].split(f'\n<!-- {name}:end -->', 1)[0]


@pytest.mark.parametrize('document, table', [('docs/nodes.md', 'nodes'),
                                             ('docs/nodes.md', 'topics'),
                                             ('README.md', 'nodes')])
def test_topic_and_node_tables_are_generated_from_the_contract(document, table):
    from nftsmc_bringup.api.tables import TABLES
    generate = TABLES[table][0]
    section = generated_section((ROOT / document).read_text(), TABLES[table][1])
    assert section == generate(), f'run: nftsmc tables {table} --update {document}'


def test_no_topic_or_node_table_is_written_by_hand():
    for path in [ROOT / 'README.md', *sorted(DOCS.glob('*.md'))]:
        text = path.read_text()
        for name in ('nodes', 'topics'):
            if f'<!-- {name}:begin -->' in text:
                text = text.replace(generated_section(text, name), '')
        for header in ('| topic |', '| executable |'):
            assert header not in text, f'{path.name}: a {header} table not generated'


def test_a_changed_field_changes_the_topics_table(monkeypatch):
    from nftsmc_bringup.api.tables import topics_table
    from nftsmc_ros import interface
    before = topics_table()
    kind, names = interface.FIELDS['state']
    monkeypatch.setitem(interface.FIELDS, 'state', (kind, ('x1', 'x3', 'x2')))
    after = topics_table()
    assert after != before and 'vector.y = x3' in after
