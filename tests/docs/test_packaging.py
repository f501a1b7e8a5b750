"""What a stock Jazzy user runs and cannot be run here (docker) is at least consistent with
the packages: executables, parameter files and paths all exist (the launch file is
evaluated: test_launch.py)."""
import ast
import pathlib
import re
import xml.etree.ElementTree as ElementTree

import pytest
import yaml

ROOT = pathlib.Path(__file__).resolve().parents[2]
SRC = ROOT / 'src'
PACKAGES = sorted(p.parent.name for p in SRC.glob('*/package.xml'))


def console_scripts(package):
    """{executable name: 'module:function'} from a package's setup.py."""
    tree = ast.parse((SRC / package / 'setup.py').read_text())
    scripts = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and ' = ' in node.value:
            name, target = (part.strip() for part in node.value.split('='))
            scripts[name] = target
    return scripts


@pytest.mark.parametrize('package', PACKAGES)
def test_every_package_is_an_ament_python_package(package):
    root = ElementTree.parse(SRC / package / 'package.xml').getroot()
    assert root.get('format') == '3'
    assert root.findtext('name') == package
    assert root.find('export/build_type').text == 'ament_python'
    assert (SRC / package / 'resource' / package).is_file()
    assert f'$base/lib/{package}' in (SRC / package / 'setup.cfg').read_text()
    for target in console_scripts(package).values():
        module, function = target.split(':')
        path = SRC / package / (module.replace('.', '/') + '.py')
        assert f'def {function}(' in path.read_text(), target


def test_compose_services_run_installed_executables_and_config():
    compose = yaml.safe_load((ROOT / 'docker' / 'compose.yaml').read_text())
    services = compose['services']
    assert {'plant', 'observer', 'controller'} <= set(services)
    for name in ('plant', 'observer', 'controller'):
        command = services[name]['command']
        assert command[:4] == ['ros2', 'run', f'nftsmc_{name}', f'{name}_node']
        params = command[command.index('--params-file') + 1]
        config = params.split('/share/nftsmc_bringup/')[1].replace('${EXAMPLE:-1}', '1')
        assert (SRC / 'nftsmc_bringup' / config).is_file()
    assert compose['networks']['loop']['internal'] is True
    recorder = services['recorder']['command']
    assert recorder[:4] == ['ros2', 'run', 'nftsmc_recorder', 'recorder_node']
    assert 'recorder_node' in console_scripts('nftsmc_recorder')
    assert 'wait_for_subscribers:=3' in services['plant']['command']
    # the loop services run at the main job's realtime rate unless RATE_HZ names another
    from nftsmc_bringup.api.loop import REALTIME_RATE_HZ
    for name in ('plant', 'observer', 'controller', 'loop'):
        assert f'rate_hz:=${{RATE_HZ:-{REALTIME_RATE_HZ!r}}}' in services[name]['command']


def test_dockerfile_copies_what_exists_and_launches_the_bringup():
    dockerfile = (ROOT / 'docker' / 'Dockerfile').read_text()
    assert dockerfile.startswith('#') and 'FROM ros:jazzy-ros-base' in dockerfile
    for source in re.findall(r'^COPY (\S+) ', dockerfile, re.M):
        assert (ROOT / source).exists(), source
    entrypoint = ROOT / 'docker' / 'entrypoint.sh'
    assert entrypoint.stat().st_mode & 0o111
    cmd = re.search(r'^CMD \[(.*)\]$', dockerfile, re.M).group(1)
    assert '"nftsmc_bringup", "nftsmc.launch.py"' in cmd


@pytest.mark.parametrize('example', [1, 2])
def test_example_parameter_files_are_generated_from_the_schema(tmp_path, example):
    from nftsmc_bringup.api.scenario import example_config_header, write_node_params
    from nftsmc_core.params import for_example
    expected = write_node_params(for_example(example), tmp_path / 'x.yaml',
                                 example_config_header(example))
    shipped = SRC / 'nftsmc_bringup' / 'config' / f'example{example}.yaml'
    assert shipped.read_text() == pathlib.Path(expected).read_text()
