"""Start the planner's Streamlit server in this process, with the models already loaded.

The command line (:mod:`dmpmanifold.cli.app`) loads every model first, so a bad path is an
error before any server starts, then hands them to :func:`serve`. Streamlit runs the page
script (:mod:`.page`) in a thread of this same process, so the page reads the loaded models
from here (:func:`models`) instead of loading them again on every visit.
"""

from __future__ import annotations

import importlib.util
import os
import socket
from pathlib import Path
from typing import Sequence

from ..errors import ValidationError
from .planning import LoadedModel

__all__ = ["INSTALL_HINT", "check_installed", "check_port_free", "models", "set_models", "serve", "PAGE",
           "page_url", "streamlit_flags", "ERROR_DETAILS"]

# not `pip install -e .[app]`: that needs the clone, and a wheel's user has none
INSTALL_HINT = "install the app extra: pip install 'dmpmanifold[app]'"
PAGE: Path = Path(__file__).with_name("page.py")
#: a page run by ``streamlit run page.py`` (without the command) loads these folders (os.pathsep-separated)
MODELS_ENV = "DMPMANIFOLD_APP_MODELS"

#: what the browser shows of an exception the page script did not catch (Streamlit's
#: ``client.showErrorDetails``; its default "full" sends the message and the whole traceback,
#: with the server's paths). "type": the exception's class and Streamlit's generic sentence;
#: the message and the traceback go to the server's log only
ERROR_DETAILS = "type"

_MODELS: list[LoadedModel] = []


def check_installed() -> None:
    """Refuse, naming the extra to install, when Streamlit or Plotly is missing.

    Raises
    ------
    ValidationError
    """
    missing = [name for name in ("streamlit", "plotly") if importlib.util.find_spec(name) is None]
    if missing:
        raise ValidationError(f"dmpmanifold app needs {' and '.join(missing)}: {INSTALL_HINT}")


def check_port_free(host: str, port: int) -> None:
    """Refuse a port something already listens on (before the models are trained and the server started).

    Raises
    ------
    OSError
        Naming the address and the system's reason.
    """
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except socket.gaierror as exc:
        raise ValidationError(f"--host {host}: {exc.strerror or exc}") from None
    family, _, _, _, addr = infos[0]
    with socket.socket(family, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind(addr)
        except OSError as exc:
            raise OSError(exc.errno, exc.strerror, f"{host}:{port}") from None


def set_models(loaded: Sequence[LoadedModel]) -> None:
    """The models the page serves (in the task selector's order)."""
    _MODELS[:] = list(loaded)


def models() -> list[LoadedModel]:
    """The models set by :func:`set_models`; if none were (a bare ``streamlit run page.py``),
    the folders named by ``DMPMANIFOLD_APP_MODELS``, else the built-in default models."""
    if not _MODELS:
        from .planning import default_models, load_models

        folders = [p for p in os.environ.get(MODELS_ENV, "").split(os.pathsep) if p]
        set_models(load_models(folders) if folders else default_models())
    return _MODELS


def page_url(host: str, port: int) -> str:
    """The page's address: ``http://host:port``, an IPv6 host in brackets (``http://[::1]:8765``,
    RFC 3986; ``http://::1:8765`` is no address a browser opens)."""
    return f"http://[{host}]:{port}" if ":" in host and not host.startswith("[") else f"http://{host}:{port}"


def streamlit_flags(host: str, port: int) -> dict[str, object]:
    """Streamlit's options for :func:`serve`, set here, not read from the user's config:
    headless (no browser opened on the server), no usage statistics, no file watcher (the page
    is part of the installed package, not a script being edited), and no traceback in the
    browser (:data:`ERROR_DETAILS`)."""
    return {"server.address": host, "server.port": int(port), "server.headless": True,
            "browser.gatherUsageStats": False, "server.fileWatcherType": "none", "server.runOnSave": False,
            "global.developmentMode": False, "client.toolbarMode": "minimal",
            "client.showErrorDetails": ERROR_DETAILS}


def serve(loaded: Sequence[LoadedModel], host: str = "127.0.0.1", port: int = 8501) -> None:
    """Serve the page at :func:`page_url` until interrupted (blocks), with :func:`streamlit_flags`."""
    check_installed()
    from streamlit import config as st_config
    from streamlit.web import bootstrap

    set_models(loaded)
    flags = streamlit_flags(host, port)
    st_config._main_script_path = str(PAGE)  # as `streamlit run` sets it before loading the options
    bootstrap.load_config_options(flag_options=flags)
    bootstrap.run(str(PAGE), False, [], flags)
