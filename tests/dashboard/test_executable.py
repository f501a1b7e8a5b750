"""The dashboard executable and ``nftsmc dashboard`` from the colcon install (and, for its
arguments, the Foxglove bridge's): they print the URL, refuse a bad port or host and a port
in use with one line and status 2, and serve the page (with its bundled assets) and nothing
a foreign Origin may use.  No loop runs here and
nothing is timed, so these run with the deterministic tests, beside others."""
import re
import socket
import subprocess
import urllib.error
import urllib.request

import pytest

from nftsmc_bringup.api.processes import start_process, stop_processes

from integration.harness import executable, job_environment, wait_for


def run(argv, timeout=60):
    return subprocess.run(argv, env=job_environment(), capture_output=True, text=True,
                          timeout=timeout)


@pytest.mark.parametrize('name, args, message', [
    *(('dashboard', args, message) for args, message in [
        (['--window', '-1'], 'must be > 0'),
        (['--window', '1e7'], 'must be > 0 and < 1e6'),
        (['--max-rate', '0'], 'argument --max-rate'),     # the verb hands every option over
    ]),
    ('foxglove', ['--topics', 'x'], 'unrecognized arguments: --topics x'),
    *((name, args, message) for name in ('dashboard', 'foxglove') for args, message in [
        (['--port', '99999'], 'port must be 0-65535'),
        (['--port', 'http'], 'not a port number'),
        (['--host', 'no-such-host.invalid'], 'cannot listen on no-such-host.invalid'),
        (['--host', '192.0.2.1'], 'cannot listen on 192.0.2.1'),  # not an address of this host
        (['--niceness', '25'], 'argument --niceness'),
    ]),
])
def test_bad_arguments_are_one_line_and_status_2(name, args, message):
    """(the dashboard and the Foxglove bridge, executables of this package alike)"""
    for argv in ([executable('nftsmc_dashboard', name)],
                 [executable('nftsmc_bringup', 'nftsmc'), name]):
        result = run(argv + args)
        assert result.returncode == 2, result.stderr
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and message in lines[0], result.stderr


@pytest.mark.parametrize('name', ['dashboard', 'foxglove'])
def test_a_port_in_use_is_one_line_and_status_2(name):
    with socket.socket() as taken:
        taken.bind(('127.0.0.1', 0))
        taken.listen()
        port = taken.getsockname()[1]
        result = run([executable('nftsmc_dashboard', name), '--port', str(port)])
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith(f'{name}: error: cannot listen on 127.0.0.1:{port}: ')
    assert 'Address already in use' in lines[0]


def test_nftsmc_dashboard_prints_the_url_and_serves_the_page_offline(tmp_path):
    log = tmp_path / 'dashboard.log'
    process, stream = start_process([executable('nftsmc_bringup', 'nftsmc'), 'dashboard',
                                     '--port', '0'], job_environment(), str(log))
    try:
        wait_for(lambda: 'dashboard: http://' in log.read_text() or process.poll() is not None,
                 30, 'the URL')
        url = re.search(r'dashboard: (http://127\.0\.0\.1:\d+/)', log.read_text()).group(1)
        page = urllib.request.urlopen(url, timeout=10).read().decode()
        for asset in re.findall(r'(?:src|href)="([^"]+)"', page):
            assert asset.startswith('/static/'), asset          # nothing from elsewhere
            assert urllib.request.urlopen(url + asset[1:], timeout=10).status == 200
        request = urllib.request.Request(url + 'ws', headers={
            'Origin': 'http://evil.example', 'Connection': 'Upgrade', 'Upgrade': 'websocket',
            'Sec-WebSocket-Version': '13', 'Sec-WebSocket-Key': 'dGhlIHNhbXBsZSBub25jZQ=='})
        with pytest.raises(urllib.error.HTTPError) as caught:
            urllib.request.urlopen(request, timeout=10)
        assert caught.value.code == 403
    finally:
        stop_processes([process], 5.0)
        stream.close()
    assert process.returncode == 0, log.read_text()
