"""What a stock Jazzy user runs and cannot be run here (ros2 launch, docker) is at least
consistent with the packages: executables, parameter files and paths all exist."""
import ast
import pathlib
import py_compile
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


def test_launch_file_starts_the_three_node_executables_with_existing_config():
    launch = SRC / 'nftsmc_bringup' / 'launch' / 'nftsmc.launch.py'
    py_compile.compile(str(launch), doraise=True)
    text = launch.read_text()
    from nftsmc_bringup.api.loop import LOOP_NODES
    for name in LOOP_NODES:
        assert f'{name}_node' in console_scripts(f'nftsmc_{name}')
    assert "LifecycleNode(package=f'nftsmc_{name}', executable=f'{name}_node'" in text
    # composed:=true starts the one-process executable instead of the three
    assert 'composed' in console_scripts('nftsmc_bringup')
    assert "package='nftsmc_bringup', executable='composed'" in text
    choices = re.search(r"'example', default_value='1', choices=\[(.*?)\]", text).group(1)
    for example in re.findall(r"'(\d)'", choices):
        assert (SRC / 'nftsmc_bringup' / 'config' / f'example{example}.yaml').is_file()


def test_launch_file_and_nftsmc_run_start_the_loop_from_one_description():
    # the processes, their order and their extra parameters come from nftsmc_bringup.api.loop
    # in both (the launch file cannot be run here: no ros2launch on the pip path)
    tree = ast.parse((SRC / 'nftsmc_bringup' / 'launch' / 'nftsmc.launch.py').read_text())
    imported = {alias.name for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)
                and node.module == 'nftsmc_bringup.api.loop' for alias in node.names}
    used = {node.id for node in ast.walk(tree) if isinstance(node, ast.Name)}
    for name in ('LOOP_NODES', 'plant_parameters', 'recorder_parameters', 'LIFECYCLE_SEQUENCE',
                 'loop_rate'):
        assert name in imported and name in used, name
    run = (SRC / 'nftsmc_bringup' / 'nftsmc_bringup' / 'verb' / 'run.py').read_text()
    assert 'plant_parameters(record=True)' in run and 'recorder_parameters(values)' in run
    assert 'rate_for_mode=loop_rate' in run             # the same rate without rate:=/--rate
    from nftsmc_bringup.api.loop import plant_parameters, recorder_parameters
    from nftsmc_core.params import for_example
    assert plant_parameters(True) == {'wait_for_subscribers': 3}
    assert plant_parameters(False) == {'wait_for_subscribers': 2}
    lockstep = {**for_example(1), 'mode': 'lockstep'}
    assert recorder_parameters(lockstep) == {'niceness': lockstep['niceness']}
    assert recorder_parameters({**lockstep, 'mode': 'realtime'}) == {}


def test_launch_file_brings_the_managed_nodes_up_in_order_with_jazzys_launch_ros_api():
    # configure, then activate, observer, controller, plant; each once the one before is in
    # its state (launch_ros's LifecycleNode, ChangeState and OnStateTransition, as on jazzy)
    from nftsmc_bringup.api.loop import LIFECYCLE_SEQUENCE
    transitions = [transition for _, transition, _ in LIFECYCLE_SEQUENCE]
    assert transitions == ['configure'] * 3 + ['activate'] * 3   # all configured first
    for transition, goal in (('configure', 'inactive'), ('activate', 'active')):
        # the plant last: its run starts once observer and controller are active
        assert [(node, g) for node, t, g in LIFECYCLE_SEQUENCE if t == transition] == [
            ('observer', goal), ('controller', goal), ('plant', goal)]
    text = (SRC / 'nftsmc_bringup' / 'launch' / 'nftsmc.launch.py').read_text()
    assert "{'autostart': False}" in text and "namespace=''" in text
    for api in ('from launch_ros.actions import LifecycleNode',
                'from launch_ros.event_handlers import OnStateTransition',
                'from launch_ros.events.lifecycle import ChangeState',
                'from launch.events import matches_action', 'handle_once=True'):
        assert api in text, api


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


def test_launch_file_records_by_default_with_the_recorder_executable():
    text = (SRC / 'nftsmc_bringup' / 'launch' / 'nftsmc.launch.py').read_text()
    assert "package='nftsmc_recorder', executable='recorder_node'" in text
    assert "DeclareLaunchArgument('record', default_value='true'" in text
    assert 'recorder_node' in console_scripts('nftsmc_recorder')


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
