"""The dashboard's web server (aiohttp): the page, its assets and one websocket.

ROS-free: it talks to a *backend* (the ROS bridge, or a test's fake) with

* ``backend.catalogue``: {node: {name: parameter_info}} of the nodes that answer;
* ``backend.initial_messages()``: what a page gets when it connects (hello, every node's
  parameters, the samples of the window so far);
* ``backend.drain()``: the messages for every page since the last call (new samples,
  parameters changed), called :data:`PUSH_RATE` times a second;
* ``await backend.set(request)``: apply a checked :class:`~nftsmc_dashboard.model.Request`
  through the node's parameter services; returns the result message.

The server serves a fixed list of files (no path from the request reaches the file system),
upgrades ``/ws`` only for an Origin of :func:`~nftsmc_dashboard.model.allowed_origins`
(403 otherwise: another site open in the same browser cannot drive the loop), and passes
on nothing but checked set requests.
"""
import asyncio
import os

from aiohttp import WSMsgType, web

from . import model

__all__ = ['make_app', 'STATIC_DIR', 'FILES', 'PUSH_RATE', 'ORIGINS']

STATIC_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'static')
#: URL path -> (file in STATIC_DIR, content type); nothing else is served.
FILES = {
    '/': ('index.html', 'text/html'),
    '/static/dashboard.js': ('dashboard.js', 'text/javascript'),
    '/static/dashboard.css': ('dashboard.css', 'text/css'),
    '/static/uPlot.iife.min.js': ('uPlot.iife.min.js', 'text/javascript'),
    '/static/uPlot.min.css': ('uPlot.min.css', 'text/css'),
    '/static/uPlot.LICENSE': ('uPlot.LICENSE', 'text/plain'),
}
PUSH_RATE = 25.0          # pushes per second to each page
CLIENT_BACKLOG = 100      # messages queued for a page that reads slowly, then it is dropped
BACKEND = web.AppKey('backend', object)
ORIGINS = web.AppKey('origins', set)      # grows by the port's origins once it is known
CLIENTS = web.AppKey('clients', set)
PUSH_PERIOD = web.AppKey('push_period', float)
PUSHER = web.AppKey('pusher', asyncio.Future)
HEADERS = {
    # the page's own files only; its websocket goes to its own origin
    'Content-Security-Policy': "default-src 'none'; script-src 'self'; style-src 'self'; "
                               "img-src 'self' data:; connect-src 'self'; "
                               "frame-ancestors 'none'; base-uri 'none'; form-action 'none'",
    'X-Content-Type-Options': 'nosniff',
    'Referrer-Policy': 'no-referrer',
    'Cache-Control': 'no-store',
}


def make_app(backend, origins, static_dir=STATIC_DIR, push_rate=PUSH_RATE):
    """The aiohttp application of the dashboard; ``origins``: the allowed websocket Origins."""
    app = web.Application(client_max_size=model.MAX_REQUEST_BYTES)
    app[BACKEND] = backend
    app[ORIGINS] = set(origins)
    app[CLIENTS] = set()
    app[PUSH_PERIOD] = 1.0 / push_rate
    files = {path: (os.path.join(static_dir, name), kind) for path, (name, kind) in FILES.items()}

    async def serve(request):
        path, kind = files[request.path]
        return web.FileResponse(path, headers={**HEADERS, 'Content-Type': kind})

    for path in files:
        app.router.add_get(path, serve)
    app.router.add_get('/ws', _websocket)
    app.on_startup.append(_start_pushing)
    app.on_shutdown.append(_close_clients)
    return app


class _Client:
    """One page: a queue of messages and the task that writes them."""

    def __init__(self, ws):
        self.ws = ws
        self.queue = asyncio.Queue(maxsize=CLIENT_BACKLOG)
        self.writer = asyncio.ensure_future(self._write())

    def send(self, text):
        try:
            self.queue.put_nowait(text)
        except asyncio.QueueFull:       # a page that stopped reading: let it go
            self.writer.cancel()
            asyncio.ensure_future(self.ws.close())

    async def _write(self):
        while True:
            text = await self.queue.get()
            await self.ws.send_str(text)


async def _websocket(request):
    app = request.app
    origin = request.headers.get('Origin')
    if origin not in app[ORIGINS]:
        return web.Response(status=403, text='websocket refused: Origin '
                            f'{origin or "(none)"} is not this dashboard\'s\n', headers=HEADERS)
    ws = web.WebSocketResponse(heartbeat=10.0, max_msg_size=model.MAX_REQUEST_BYTES)
    await ws.prepare(request)
    backend = app[BACKEND]
    client = _Client(ws)
    for message in backend.initial_messages():
        client.send(model.dumps(message))
    app[CLIENTS].add(client)
    try:
        async for message in ws:
            if message.type != WSMsgType.TEXT:
                client.send(model.dumps(model.result_message(None, None, (), False,
                                                             'requests are JSON text')))
                continue
            asyncio.ensure_future(_answer(backend, client, message.data))
    finally:
        app[CLIENTS].discard(client)
        client.writer.cancel()
    return ws


async def _answer(backend, client, text):
    try:
        request = model.parse_request(text, backend.catalogue)
    except model.RequestError as exc:
        client.send(model.dumps(model.result_message(exc.request_id, exc.node, (), False,
                                                     str(exc))))
        return
    if isinstance(request, model.TransitionRequest):
        client.send(model.dumps(await backend.transition(request)))
    elif isinstance(request, model.SetpointRequest):
        client.send(model.dumps(await backend.setpoint(request)))
    else:
        client.send(model.dumps(await backend.set(request)))


async def _push(app):
    backend, period = app[BACKEND], app[PUSH_PERIOD]
    loop = asyncio.get_running_loop()
    deadline = loop.time()
    while True:
        # on a fixed schedule (the work of a push does not stretch the period); after a
        # stall, on from now rather than a burst of the pushes missed
        deadline = max(deadline + period, loop.time())
        await asyncio.sleep(deadline - loop.time())
        messages = [model.dumps(message) for message in backend.drain()]
        for client in list(app[CLIENTS]):
            for text in messages:
                client.send(text)


async def _start_pushing(app):
    app[PUSHER] = asyncio.ensure_future(_push(app))


async def _close_clients(app):
    app[PUSHER].cancel()
    for client in list(app[CLIENTS]):
        client.writer.cancel()
        await client.ws.close()
