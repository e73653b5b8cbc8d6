"""``dmpmanifold app``: the interactive planner in the browser (:mod:`dmpmanifold.app`).

Every ``--model`` is loaded (and checked) before the server starts, so a bad path is the usual
one-line error and exit status 2; without ``--model`` the built-in models are trained first
(seconds). Then Streamlit serves the page at ``http://HOST:PORT`` until Ctrl-C (or SIGTERM),
which Streamlit takes as the normal end of a server: it stops and the command exits 0.
"""

from __future__ import annotations

import argparse
import sys

from ._commands import COMMAND_HELP
from ._common import check_int_range

DEFAULT_PORT = 8501
"""Streamlit's usual port."""


def register(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser("app", help=COMMAND_HELP["app"])
    p.add_argument("--model", action="append", metavar="PATH",
                   help="map folder (from `fit`), adapter bundle or library folder; repeat to list several in the "
                        "page's task selector (default: train the throw's kernel map and library on the built-in "
                        "simulation at start-up)")
    p.add_argument("--port", type=int, default=DEFAULT_PORT, help=f"port to serve on (default {DEFAULT_PORT})")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to bind (default 127.0.0.1: this machine only; 0.0.0.0 serves the network)")
    p.set_defaults(func=run)
    return p


def bare_host(host: str) -> str:
    """``host`` without the brackets of an IPv6 address as a URL writes it (``[::1]`` -> ``::1``):
    the address printed has them, so a user may type them back, but no resolver or bind takes them."""
    return host[1:-1] if len(host) > 2 and host.startswith("[") and host.endswith("]") else host


def run(args: argparse.Namespace) -> int:
    from ..app.server import check_installed, check_port_free

    check_int_range(args.port, "--port", 1, 65535)
    check_installed()  # before any work: the page cannot be served without the app extra
    host = bare_host(args.host)
    check_port_free(host, args.port)
    from ..app.planning import default_models, load_models
    from ..app.server import page_url, serve

    if args.model:  # labelled by what tells their paths apart (a/model, b/model)
        loaded = load_models(args.model)
    else:
        print("dmpmanifold app: training the built-in models (the throw's kernel map and library) ...",
              file=sys.stderr, flush=True)
        loaded = default_models()
    print(f"dmpmanifold app: serving {len(loaded)} model(s) at {page_url(host, args.port)} (Ctrl-C stops)",
          file=sys.stderr, flush=True)
    serve(loaded, host, args.port)
    return 0
