"""``alpc explore``: the design explorer, one page served locally (Panel on Bokeh)."""
from __future__ import annotations

import signal
import socket
import sys

from alpc.cli.options import add_parameter_options

LOOPBACK = ("127.0.0.1", "localhost", "::1")


def register(sub) -> None:
    exp = sub.add_parser("explore", help="explore a design live in the browser: sliders, curves, metrics")
    add_parameter_options(exp)  # --params SET|FILE and --set NAME=VALUE: the design the page starts from
    exp.add_argument("--port", default="5006", help="TCP port (default 5006)")
    exp.add_argument("--host", default="127.0.0.1",
                     help="address to listen on (default 127.0.0.1: this machine only; the page has no authentication)")
    exp.add_argument("--duration", default="30s", help="starting scenario duration (default 30s, at most 120 s)")
    exp.add_argument("--no-browser", action="store_true", help="do not open a browser")
    exp.set_defaults(func=_cmd_explore)


def _cmd_explore(args) -> int:
    from alpc.cli.options import load_parameters, time_value
    from alpc.errors import ScenarioError
    from alpc.explore.core import explore, explorer_scenario

    from alpc.cli.options import count

    args.port = count(args.port, "--port")
    if not 1 <= args.port <= 65535:
        raise ScenarioError(f"--port = {args.port} must be between 1 and 65535")
    pset = load_parameters(args)
    duration = time_value(args.duration, "--duration")
    scenario = explorer_scenario(duration, origin="--duration")
    explore(pset, scenario)  # fails here, before serving, if the design cannot run; and loads the compiled model

    try:
        import panel as pn
    except ImportError:
        from alpc.errors import AlpcError

        raise AlpcError("alpc explore needs panel and bokeh, which are not installed; "
                        "install them with pip install 'alpc-sim[explore]' (in a clone of alpc: pip install '.[explore]')") from None

    from alpc.explore.app import page

    if args.host not in LOOPBACK:
        print(f"alpc: warning: listening on {args.host}: anyone who can reach this address can use the page; "
              f"it has no authentication", file=sys.stderr)
    # The page's websocket accepts only pages loaded from these hosts, so another web site open in
    # the same browser cannot drive the explorer (Bokeh's origin check).
    origins = {args.host, "localhost", "127.0.0.1"}
    if args.host in ("0.0.0.0", "::"):  # all interfaces: the names and addresses of this machine
        origins |= {socket.gethostname(), socket.getfqdn()}
        try:
            origins |= {info[4][0] for info in socket.getaddrinfo(socket.gethostname(), None)}
        except OSError:
            pass
    try:  # the page factory takes nothing from the request: no paths, commands or code
        server = pn.serve(lambda: page(pset, scenario.duration), port=args.port, address=args.host,
                          websocket_origin=sorted(f"{h}:{args.port}" for h in origins),
                          show=False, start=False, title="alpc explore", verbose=False)
    except OSError as exc:
        raise ScenarioError(f"--port {args.port}: cannot listen on {args.host}:{args.port} "
                            f"({exc.strerror or exc}); choose another --port") from None
    shown = f"[{args.host}]" if ":" in args.host else args.host
    url = f"http://{shown}:{server.port}/"
    interrupted = []

    def stop(*_):  # Ctrl-C: stop the loop, then exit 130 like every command
        interrupted.append(True)
        server.io_loop.asyncio_loop.call_soon_threadsafe(server.io_loop.stop)

    signal.signal(signal.SIGINT, stop)
    server.start()
    print(f"alpc explore: parameter set '{pset.name}' at {url} (Ctrl-C to stop)", flush=True)
    if not args.no_browser:
        import webbrowser

        server.io_loop.add_callback(lambda: webbrowser.open(url))
    try:
        server.io_loop.start()
    finally:
        server.stop()
    if interrupted:
        raise KeyboardInterrupt
    return 0
