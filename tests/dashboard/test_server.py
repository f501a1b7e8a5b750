"""The dashboard's web server against a fake backend (aiohttp's test client): the files it
serves, the Origin check of the websocket, what a page gets and what it may send."""
import asyncio
import json

from aiohttp import WSServerHandshakeError
from aiohttp.test_utils import TestClient, TestServer
import pytest

from nftsmc_dashboard import model, server

ORIGIN = 'http://127.0.0.1:8080'


class FakeBackend:
    def __init__(self):
        self.catalogue = {'controller': {
            'kappa': model.parameter_info('kappa', 3, 1.0, float_range=(0.0, float('inf')))}}
        self.outbox = []
        self.requests = []

    def initial_messages(self):
        return [model.hello_message(10.0, 250.0, 25.0),
                model.parameters_message('controller', self.catalogue['controller'].values())]

    def drain(self):
        messages, self.outbox = self.outbox, []
        return messages

    async def set(self, request):
        self.requests.append(request)
        return model.result_message(request.id, request.node, request.values, True)

    async def transition(self, request):
        self.requests.append(request)
        return model.result_message(request.id, request.node, (), False, 'refused (inactive)')

    async def setpoint(self, request):
        self.requests.append(request)
        return model.result_message(request.id, 'controller', (), True, '')


def run(scenario):
    async def main():
        backend = FakeBackend()
        app = server.make_app(backend, model.allowed_origins('127.0.0.1', 8080), push_rate=100)
        async with TestClient(TestServer(app)) as client:
            await scenario(client, backend)
    asyncio.run(main())


def test_the_page_and_its_assets_are_served_with_a_strict_policy():
    async def scenario(client, backend):
        for path in server.FILES:
            response = await client.get(path)
            assert response.status == 200, path
            assert response.headers['X-Content-Type-Options'] == 'nosniff'
            assert "default-src 'none'" in response.headers['Content-Security-Policy']
        page = await (await client.get('/')).text()
        assert 'uPlot.iife.min.js' in page and 'http' not in page.replace('http-equiv', '')
        for path in ('/static/../server.py', '/static/server.py', '/etc/passwd', '/ws2'):
            assert (await client.get(path)).status == 404, path
        assert (await client.post('/', data='x')).status == 405
    run(scenario)


def test_the_bundled_uplot_is_the_pinned_version():
    with open(f'{server.STATIC_DIR}/uPlot.iife.min.js') as stream:
        assert stream.readline().startswith('/*! https://github.com/leeoniya/uPlot (v1.6.32)')


@pytest.mark.parametrize('origin', [None, 'http://evil.example', 'http://127.0.0.1:8081',
                                    'https://127.0.0.1:8080', 'null', 'http://127.0.0.1:8080.evil'])
def test_a_websocket_from_another_origin_is_refused_with_403(origin):
    async def scenario(client, backend):
        headers = {'Origin': origin} if origin else {}
        with pytest.raises(WSServerHandshakeError) as caught:
            await client.ws_connect('/ws', headers=headers)
        assert caught.value.status == 403
    run(scenario)


@pytest.mark.parametrize('origin', sorted(model.allowed_origins('127.0.0.1', 8080)))
def test_the_pages_own_origin_connects_and_gets_hello_and_the_parameters(origin):
    async def scenario(client, backend):
        ws = await client.ws_connect('/ws', headers={'Origin': origin})
        hello = await ws.receive_json(timeout=5)
        assert hello['type'] == 'hello' and hello['signals'] == list(model.SIGNALS)
        parameters = await ws.receive_json(timeout=5)
        assert parameters['type'] == 'parameters' and parameters['node'] == 'controller'
        backend.outbox.append(model.samples_message([[0.0] * len(model.SIGNALS)]))
        pushed = await ws.receive_json(timeout=5)
        assert pushed['type'] == 'samples'
        await ws.close()
    run(scenario)


def test_a_checked_request_reaches_the_backend_and_a_bad_one_never_does():
    async def scenario(client, backend):
        ws = await client.ws_connect('/ws', headers={'Origin': ORIGIN})
        await ws.receive_json(timeout=5)
        await ws.receive_json(timeout=5)
        await ws.send_str(json.dumps({'type': 'set', 'id': 1, 'node': 'controller',
                                      'values': {'kappa': 'NaN'}}))
        refused = await ws.receive_json(timeout=5)
        assert refused['type'] == 'result' and refused['id'] == 1 and not refused['ok']
        assert 'number' in refused['reason']
        await ws.send_str('{"type": "set", "id": 2, "node": "controller", '
                          '"values": {"kappa": NaN}}')
        assert not (await ws.receive_json(timeout=5))['ok']
        await ws.send_bytes(b'\x00\x01')
        assert not (await ws.receive_json(timeout=5))['ok']
        assert backend.requests == []
        await ws.send_str(json.dumps({'type': 'set', 'id': 3, 'node': 'controller',
                                      'values': {'kappa': 2}, 'atomic': True}))
        accepted = await ws.receive_json(timeout=5)
        assert accepted['ok'] and accepted['id'] == 3
        assert backend.requests == [model.Request(3, 'controller', {'kappa': 2.0}, True)]
        await ws.close()
    run(scenario)


def test_a_lifecycle_request_reaches_the_backends_transition_and_a_bad_one_never_does():
    async def scenario(client, backend):
        ws = await client.ws_connect('/ws', headers={'Origin': ORIGIN})
        await ws.receive_json(timeout=5)
        await ws.receive_json(timeout=5)
        await ws.send_str(json.dumps({'type': 'transition', 'id': 1, 'node': 'controller',
                                      'transition': 'cleanup'}))
        refused = await ws.receive_json(timeout=5)
        assert not refused['ok'] and 'activate, deactivate' in refused['reason']
        assert backend.requests == []
        await ws.send_str(json.dumps({'type': 'transition', 'id': 2, 'node': 'controller',
                                      'transition': 'deactivate'}))
        answer = await ws.receive_json(timeout=5)
        # the backend's answer, the node's refusal with it, goes back as it is
        assert answer == model.result_message(2, 'controller', (), False, 'refused (inactive)')
        assert backend.requests == [model.TransitionRequest(2, 'controller', 'deactivate')]
        await ws.close()
    run(scenario)


def test_a_setpoint_reaches_the_backend_and_a_bad_one_never_does():
    async def scenario(client, backend):
        ws = await client.ws_connect('/ws', headers={'Origin': ORIGIN})
        await ws.receive_json(timeout=5)
        await ws.receive_json(timeout=5)
        await ws.send_str('{"type": "setpoint", "id": 1, "value": NaN}')
        assert not (await ws.receive_json(timeout=5))['ok']
        assert backend.requests == []
        await ws.send_str(json.dumps({'type': 'setpoint', 'id': 2, 'value': 0.5}))
        answer = await ws.receive_json(timeout=5)
        assert answer['ok'] and answer['id'] == 2
        assert backend.requests == [model.SetpointRequest(2, 0.5)]
        await ws.close()
    run(scenario)


def test_an_oversized_message_closes_the_socket_without_reaching_the_backend():
    async def scenario(client, backend):
        ws = await client.ws_connect('/ws', headers={'Origin': ORIGIN})
        await ws.send_str('x' * (model.MAX_REQUEST_BYTES + 10))
        while (await ws.receive(timeout=5)).type.name not in ('CLOSE', 'CLOSED', 'CLOSING'):
            pass
        assert backend.requests == []
    run(scenario)
