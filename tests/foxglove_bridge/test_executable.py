"""The foxglove executable and ``nftsmc foxglove`` from the colcon install: a bad port or
host and a port in use are one line and status 2; it listens on loopback unless told, and
says so in one line when told otherwise.  No loop runs here and nothing is timed."""
import re
import socket
import subprocess

import pytest

from nftsmc_bringup.api.processes import start_process, stop_processes

from integration.harness import executable, job_environment, wait_for


def run(argv, timeout=60):
    return subprocess.run(argv, env=job_environment(), capture_output=True, text=True,
                          timeout=timeout)


@pytest.mark.parametrize('args, message', [
    (['--port', '99999'], 'port must be 0-65535'),
    (['--port', 'ws'], 'not a port number'),
    (['--host', 'no-such-host.invalid'], 'cannot listen on no-such-host.invalid'),
    (['--host', '192.0.2.1'], 'cannot listen on 192.0.2.1'),     # not an address of this host
    (['--niceness', '25'], 'argument --niceness'),
    (['--topics', 'x'], 'unrecognized arguments: --topics x'),
])
def test_bad_arguments_are_one_line_and_status_2(args, message):
    for argv in ([executable('nftsmc_dashboard', 'foxglove')],
                 [executable('nftsmc_bringup', 'nftsmc'), 'foxglove']):
        result = run(argv + args)
        assert result.returncode == 2, result.stderr
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and message in lines[0], result.stderr


def test_a_port_in_use_is_one_line_and_status_2():
    with socket.socket() as taken:
        taken.bind(('127.0.0.1', 0))
        taken.listen()
        port = taken.getsockname()[1]
        result = run([executable('nftsmc_dashboard', 'foxglove'), '--port', str(port)])
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith(f'foxglove: error: cannot listen on 127.0.0.1:{port}: ')
    assert 'in use' in lines[0]


@pytest.mark.parametrize('host, warned', [(None, False), ('0.0.0.0', True)])
def test_it_listens_on_loopback_unless_told_and_says_so_in_one_line(tmp_path, host, warned):
    log = tmp_path / 'foxglove.log'
    argv = [executable('nftsmc_bringup', 'nftsmc'), 'foxglove', '--port', '0']
    process, stream = start_process(argv + (['--host', host] if host else []),
                                    job_environment(), str(log))
    try:
        wait_for(lambda: 'its layout' in log.read_text() or process.poll() is not None,
                 30, 'the URL')
        text = log.read_text()
        url = re.search(r'foxglove: (ws://\S+)', text).group(1)
        assert url.startswith(f'ws://{host or "127.0.0.1"}:')
        port = int(url.rsplit(':', 1)[1])
        with socket.create_connection(('127.0.0.1', port), timeout=10):
            pass                                            # it listens there
        warnings = [line for line in text.splitlines() if 'not loopback' in line]
        assert warnings == ([f'foxglove: listening on {host}, not loopback: any host that '
                             'reaches this one can read the loop and set its gains']
                            if warned else [])
        assert re.search(r'its layout, for Import layout in the app: \S+nftsmc\.json', text)
    finally:
        stop_processes([process], 5.0)
        stream.close()
    assert process.returncode == 0, log.read_text()
