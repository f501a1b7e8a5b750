"""The foxglove executable through ``nftsmc foxglove`` from the colcon install: it listens on
loopback unless told, and says so in one line when told otherwise (its bad arguments and a
port in use: tests/dashboard/test_executable.py).  No loop runs here and nothing is timed."""
import re
import socket

import pytest

from nftsmc_bringup.api.processes import start_process, stop_processes

from integration.harness import executable, job_environment, wait_for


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
