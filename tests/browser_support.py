"""Helpers for ``tests/test_browser.py``: a real JupyterLab, driven in headless Chromium.

What a student sees is what this checks, so everything goes through the JupyterLab page itself:
the Run menu, the notebook's prompts and output areas, the ipywidgets sliders. Nothing here
talks to the kernel directly.

The pieces, in the order a test uses them:

- :func:`browser_problem` says why no browser can be driven here (or ``None``);
- :class:`JupyterLab` starts ``python -m jupyter lab`` on a free localhost port with a random
  token, isolated from the user's Jupyter settings and from the internet, and kills its process
  group when stopped;
- :func:`launch_chromium` starts Debian's ``/usr/bin/chromium`` through Playwright;
- :func:`open_notebook`, :func:`run_all_cells`, :func:`read_outputs` and :func:`move_slider`
  work the page; :func:`screenshot` saves the whole notebook, not just the visible part.

Playwright is imported only inside the functions that need it, so that ``pytest
--doctest-modules`` can import this module on a machine without it.
"""

import json
import os
import re
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from dataclasses import dataclass, field
from pathlib import Path

CHROMIUM = Path("/usr/bin/chromium")

# Chromium flags for a closed network, as root, without a display: no sandbox (root), no GPU,
# and none of the background fetches (component updates, sync, safe browsing lists, ...) that
# would otherwise try the internet at every start.
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-dev-shm-usage",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-quic",
    "--disable-default-apps",
    "--disable-extensions",
    "--no-first-run",
    "--no-default-browser-check",
    "--no-proxy-server",
    "--mute-audio",
]

# JupyterLab user settings that stop the page from fetching news or update checks.
LAB_SETTINGS = {
    "@jupyterlab/apputils-extension/notification.jupyterlab-settings": {
        "fetchNews": "false",
        "checkForUpdates": False,
    },
}

# An exception's name as Python prints it (``ValueError``, ``ZeroDivisionError``), and the
# messages ipywidgets shows in place of a widget it failed to render.
ERROR_PATTERN = re.compile(
    r"Traceback|\b[A-Z][A-Za-z]*(?:Error|Exception)\b|Error displaying widget|Failed to load model"
)

# The JupyterLab prompt of a code cell that has run: "[12]:".
EXECUTED_PROMPT = re.compile(r"^\[\d+\]:$")


def browser_problem(chromium=CHROMIUM):
    """Say why this machine cannot drive a browser, or return ``None`` if it can.

    Parameters
    ----------
    chromium : path-like
        The Chromium executable to use.

    Returns
    -------
    str or None
        What is missing and how to install it.

    Examples
    --------
    >>> browser_problem("/nonexistent/chromium").startswith("/nonexistent/chromium not found")
    True
    """
    missing = []
    if not Path(chromium).is_file():
        missing.append(f"{chromium} not found (Debian package 'chromium')")
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        missing.append("playwright is not importable (pip package 'playwright')")
    if not missing:
        return None
    return "; ".join(missing) + "; run `bash .ci/install-browser` as root"


def free_port():
    """Return a TCP port on 127.0.0.1 that nothing listens on right now.

    Examples
    --------
    >>> 1024 <= free_port() <= 65535
    True
    """
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def error_texts(texts):
    """Return the output texts that show an error: a traceback or an exception's name.

    A warning on stderr (a progress bar, a ``UserWarning``) is not an error; ``Error`` alone,
    as in a table heading, is not one either.

    Parameters
    ----------
    texts : iterable of str
        Rendered output texts.

    Returns
    -------
    list of str

    Examples
    --------
    >>> error_texts(["Error (m): 0.01", "100%|####| 10/10", "ValueError: q must have shape (4,)"])
    ['ValueError: q must have shape (4,)']
    """
    return [text for text in texts if ERROR_PATTERN.search(text)]


class JupyterLab:
    """A JupyterLab server on ``127.0.0.1``, started from this Python, isolated and offline.

    The server runs ``sys.executable -m jupyter lab`` in a new session (its own process group),
    with ``root_dir`` as its root, a random token, and its own empty config, runtime, settings
    and workspace folders under ``state_dir`` so that neither the user's Jupyter set-up nor an
    earlier run changes what the test sees. Announcements, update checks and the PyPI extension
    manager, which would fetch from the internet, are off.

    Parameters
    ----------
    root_dir : path-like
        The folder the server shows.
    state_dir : path-like
        An empty folder for the server's own files; its log is ``state_dir/jupyterlab.log``.
    """

    def __init__(self, root_dir, state_dir):
        self.root_dir = Path(root_dir)
        self.state_dir = Path(state_dir)
        self.port = free_port()
        self.token = secrets.token_hex(16)
        self.url = f"http://127.0.0.1:{self.port}"
        self.log_path = self.state_dir / "jupyterlab.log"
        self.process = None

    def command(self):
        """The command line that starts the server."""
        return [
            sys.executable, "-m", "jupyter", "lab",
            "--no-browser",
            "--allow-root",
            f"--port={self.port}",
            "--port-retries=0",
            "--ServerApp.ip=127.0.0.1",
            f"--IdentityProvider.token={self.token}",  # ServerApp.token, by its current name
            f"--ServerApp.root_dir={self.root_dir}",
            "--ServerApp.terminals_enabled=False",
            f"--NotebookNotary.data_dir={self.state_dir / 'data'}",
            "--LabApp.news_url=None",
            "--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate",
            "--LabApp.extension_manager=readonly",
        ]

    def environment(self):
        """The server's environment: this one, with Jupyter's per-user folders moved aside."""
        env = dict(os.environ)
        for name, folder in [
            ("JUPYTER_CONFIG_DIR", "config"),
            ("JUPYTER_RUNTIME_DIR", "runtime"),
            ("JUPYTERLAB_SETTINGS_DIR", "settings"),
            ("JUPYTERLAB_WORKSPACES_DIR", "workspaces"),
            ("IPYTHONDIR", "ipython"),
            (None, "data"),  # the notebook-signing key (NotebookNotary.data_dir)
        ]:
            path = self.state_dir / folder
            path.mkdir(parents=True, exist_ok=True)
            if name:
                env[name] = str(path)
        for name, settings in LAB_SETTINGS.items():
            path = self.state_dir / "settings" / name
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(json.dumps(settings))
        env["JUPYTER_PLATFORM_DIRS"] = "1"
        env["PYDEVD_DISABLE_FILE_VALIDATION"] = "1"
        # matplotlib draws inline PNGs in the kernel; keep it from looking for a display.
        env.pop("DISPLAY", None)
        env["MPLBACKEND"] = "module://matplotlib_inline.backend_inline"
        return env

    def start(self, timeout=90.0):
        """Start the server and wait until its API answers; raise with its log if it does not."""
        self.state_dir.mkdir(parents=True, exist_ok=True)
        log = open(self.log_path, "wb")
        self.process = subprocess.Popen(
            self.command(),
            cwd=self.root_dir,
            env=self.environment(),
            stdin=subprocess.DEVNULL,
            stdout=log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        log.close()
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                raise RuntimeError(
                    f"jupyter lab exited with code {self.process.returncode}:\n{self.log_tail()}"
                )
            if self.answers():
                return self
            time.sleep(0.5)
        self.stop()
        raise RuntimeError(f"jupyter lab did not answer within {timeout:.0f} s:\n{self.log_tail()}")

    def answers(self):
        """Whether ``/api/status`` answers 200 to our token (never through a proxy)."""
        opener = urllib.request.build_opener(urllib.request.ProxyHandler({}))
        request = urllib.request.Request(
            f"{self.url}/api/status", headers={"Authorization": f"token {self.token}"}
        )
        try:
            with opener.open(request, timeout=2) as response:
                return response.status == 200
        except (urllib.error.URLError, OSError):
            return False

    def stop(self, grace=10.0):
        """Stop the server and its kernels: SIGTERM to its process group, then SIGKILL.

        jupyter_client starts each kernel in a session of its own, so the kernels are not in
        the server's group: they are listed first and killed by pid if the server's own
        shutdown left any.
        """
        if self.process is None:
            return
        kernels = self._descendants()
        self._kill_group(signal.SIGTERM)
        try:
            self.process.wait(timeout=grace)
        except subprocess.TimeoutExpired:
            self._kill_group(signal.SIGKILL)
            self.process.wait(timeout=grace)
        self._kill_group(signal.SIGKILL)  # anything the server itself started and left
        for kernel in kernels:
            try:
                kernel.kill()
            except Exception:  # psutil.NoSuchProcess: already gone, as it should be
                pass

    def _descendants(self):
        try:
            import psutil  # ipykernel's own dependency, so present wherever the kernel is
            return psutil.Process(self.process.pid).children(recursive=True)
        except Exception:
            return []

    def _kill_group(self, sig):
        try:
            os.killpg(self.process.pid, sig)
        except (ProcessLookupError, PermissionError):
            pass

    def log_tail(self, lines=40):
        """The last lines of the server's log."""
        try:
            text = self.log_path.read_text(errors="replace")
        except OSError:
            return "(no log)"
        return "\n".join(text.splitlines()[-lines:])

    def notebook_url(self, path):
        """The URL that opens ``path`` (relative to the root) in JupyterLab, logged in."""
        return f"{self.url}/lab/tree/{path}?token={self.token}&reset"


def is_local(url, lab):
    """Whether the page asking for ``url`` stays on this machine: the server, blobs, data URLs.

    >>> class Lab: url = "http://127.0.0.1:8888"
    >>> [is_local(u, Lab) for u in ["http://127.0.0.1:8888/api", "blob:x", "https://pypi.org/"]]
    [True, True, False]
    """
    return url.startswith((lab.url + "/", "blob:", "data:", "about:"))


def copy_coursework(repo, dest, folder="solutions"):
    """Copy ``repo/folder`` (and its sibling data folders) to ``dest``; return the copy of folder.

    Notebooks run with their own folder as working directory; the siblings that a notebook may
    reach with a relative path (``templates/``, ``urdf/``) come along so that it finds them.
    """
    repo, dest = Path(repo), Path(dest)
    ignore = shutil.ignore_patterns(".ipynb_checkpoints", "__pycache__")
    for sibling in ["templates", "urdf"]:
        if (repo / sibling).is_dir():
            shutil.copytree(repo / sibling, dest / sibling, ignore=ignore)
    shutil.copytree(repo / folder, dest / folder, ignore=ignore)
    return dest / folder


def launch_chromium(playwright, executable=CHROMIUM):
    """Launch headless Debian Chromium through Playwright (never a downloaded browser)."""
    return playwright.chromium.launch(
        executable_path=str(executable), headless=True, args=CHROMIUM_ARGS
    )


# --- working the JupyterLab page ------------------------------------------------------------

NOTEBOOK = ".jp-NotebookPanel:not(.lm-mod-hidden)"


def open_notebook(page, lab, path, timeout=60.0):
    """Open ``path`` in JupyterLab and wait until its kernel is idle.

    Accepts JupyterLab's kernel-selection dialog with its default if it comes up (a notebook
    whose kernelspec is unknown here).
    """
    page.goto(lab.notebook_url(path), wait_until="domcontentloaded", timeout=timeout * 1000)
    page.wait_for_selector(f"{NOTEBOOK} .jp-Notebook .jp-Cell", timeout=timeout * 1000)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        dialog = page.locator(".jp-Dialog")
        if dialog.count():
            accept = dialog.locator(".jp-Dialog-button.jp-mod-accept")
            if "kernel" not in dialog.inner_text().lower() or not accept.count():
                raise RuntimeError(f"JupyterLab showed a dialog opening {path}: "
                                   f"{dialog.inner_text()!r}")
            accept.first.click()
        if kernel_status(page) == "idle":
            return
        page.wait_for_timeout(250)
    raise TimeoutError(f"the kernel of {path} was not idle within {timeout:.0f} s "
                       f"(status {kernel_status(page)!r})")


def kernel_status(page):
    """The notebook's kernel status: 'idle', 'busy', 'initializing', 'connecting', ... or None.

    Read from the status bar ("Python 3 (ipykernel) | Idle"), which stays at 'initializing' or
    'connecting' until the kernel really answers, and from the notebook toolbar's execution
    indicator, which says 'idle' early; 'idle' only when both do.
    """
    return page.evaluate(
        """(sel) => {
            const item = Array.from(document.querySelectorAll(
                '#jp-main-statusbar .jp-StatusBar-TextItem'))
                .map(el => el.textContent.trim())
                .find(text => / \\| [A-Za-z ]+$/.test(text));
            if (!item || item.startsWith('No Kernel')) return null;
            const bar = item.split(' | ').pop().toLowerCase();
            const panel = document.querySelector(sel);
            const el = panel && panel.querySelector('.jp-Notebook-ExecutionIndicator');
            const tool = el ? el.getAttribute('data-status') : null;
            return bar === 'idle' && tool !== 'idle' ? tool : bar;
        }""",
        NOTEBOOK,
    )


def menu_command(page, menu, item):
    """Click ``menu`` in the menu bar, then ``item`` in it, as a student would."""
    page.locator(".lm-MenuBar-itemLabel", has_text=re.compile(f"^{re.escape(menu)}$")).click()
    entry = page.locator(
        ".lm-Menu:not(.lm-MenuBar) .lm-Menu-item:not(.lm-mod-disabled) .lm-Menu-itemLabel",
        has_text=re.compile(f"^{re.escape(item)}$"),
    )
    entry.first.click()


def prompts(page):
    """The input prompts of the open notebook's code cells: '[3]:', '[*]:', '[ ]:'."""
    return page.evaluate(
        """(sel) => Array.from(document.querySelectorAll(
               sel + ' .jp-CodeCell .jp-InputArea-prompt'), el => el.textContent.trim())""",
        NOTEBOOK,
    )


def run_all_cells(page, timeout=240.0):
    """Clear outputs, then Run ▸ Run All Cells; wait until the run has finished.

    Finished means: the kernel is idle, no cell is queued or running (``[*]:``), and at least
    one cell shows an execution count, twice in a row half a second apart. That is either every
    code cell run, or JupyterLab stopping the run at a cell that raised: the caller checks
    which. Clearing first makes sure no output saved in the file passes for a fresh one.

    Returns
    -------
    float
        Seconds from the click on Run All Cells until finished.

    Raises
    ------
    TimeoutError
        With the prompts and kernel status if not finished within ``timeout`` seconds.
    """
    menu_command(page, "Edit", "Clear Outputs of All Cells")
    page.wait_for_function(
        "(sel) => !document.querySelector(sel + ' .jp-OutputArea-output')", arg=NOTEBOOK
    )
    start = time.monotonic()
    menu_command(page, "Run", "Run All Cells")
    settled = 0
    while time.monotonic() - start < timeout:
        shown = prompts(page)
        if time.monotonic() - start > 30 and all(p == "[ ]:" for p in shown):
            raise RuntimeError(f"Run All Cells started nothing in 30 s: kernel "
                               f"{kernel_status(page)!r}, prompts {shown}")
        finished = (
            kernel_status(page) == "idle"
            and "[*]:" not in shown
            and any(EXECUTED_PROMPT.match(p) for p in shown)
        )
        settled = settled + 1 if finished else 0
        if settled >= 2:
            return time.monotonic() - start
        page.wait_for_timeout(500)
    raise TimeoutError(
        f"Run All Cells not done within {timeout:.0f} s: kernel {kernel_status(page)!r}, "
        f"prompts {prompts(page)}"
    )


@dataclass
class Outputs:
    """What the open notebook's output areas show after a run."""

    prompts: list
    texts: list = field(default_factory=list)        # every rendered text output
    stderr: list = field(default_factory=list)       # the stderr ones among them
    widget_errors: list = field(default_factory=list)
    images: list = field(default_factory=list)       # {"kind", "width", "height"} per <img>

    @property
    def errors(self):
        """Texts that show an error, plus stderr with a traceback, plus failed widgets."""
        return error_texts(self.texts) + self.widget_errors

    @property
    def figures(self):
        """Images that are figures (not ipywidgets.Image), with nonzero natural size."""
        return [im for im in self.images if im["kind"] == "figure" and im["width"] > 0]


def read_outputs(page, timeout=30.0):
    """Read the open notebook's outputs, once every <img> in them has finished loading."""
    page.wait_for_function(
        """(sel) => Array.from(document.querySelectorAll(sel + ' .jp-OutputArea-output img'))
                      .every(img => img.complete)""",
        arg=NOTEBOOK,
        timeout=timeout * 1000,
    )
    found = page.evaluate(
        """(sel) => {
            const panel = document.querySelector(sel);
            const outs = Array.from(panel.querySelectorAll('.jp-OutputArea-output'));
            const text = el => el.innerText || el.textContent || '';
            return {
                texts: Array.from(panel.querySelectorAll(
                    '.jp-OutputArea-output .jp-RenderedText, ' +
                    '.jp-OutputArea-output[data-mime-type="application/vnd.jupyter.stderr"]'),
                    text),
                stderr: outs.filter(el => el.getAttribute('data-mime-type') ===
                                          'application/vnd.jupyter.stderr').map(text),
                widget_errors: Array.from(panel.querySelectorAll(
                    '.jp-OutputArea-output .jupyter-widgets-error-widget, ' +
                    '.jp-OutputArea-output .widget-error'), text),
                images: Array.from(panel.querySelectorAll('.jp-OutputArea-output img'), img => ({
                    kind: img.closest('.jupyter-widgets') ? 'widget' : 'figure',
                    width: img.naturalWidth, height: img.naturalHeight,
                })),
            };
        }""",
        NOTEBOOK,
    )
    return Outputs(prompts=prompts(page), **found)


def slider_labels(page):
    """The descriptions of the ipywidgets sliders in the open notebook, in order."""
    return page.evaluate(
        """(sel) => Array.from(document.querySelectorAll(sel + ' .widget-slider'),
                       el => (el.querySelector('.widget-label') || {}).textContent || '')""",
        NOTEBOOK,
    )


def _slider(page, label):
    return page.locator(f"{NOTEBOOK} .widget-slider").filter(
        has=page.locator(".widget-label", has_text=re.compile(f"^{re.escape(label)}$"))
    ).first


def slider_readout(page, label):
    """The value the slider labelled ``label`` shows, as text."""
    return _slider(page, label).locator(".widget-readout").inner_text().strip()


def move_slider(page, label, presses=6):
    """Move the slider labelled ``label`` the way a keyboard user does: focus, PageUp.

    PageUp moves a noUiSlider handle by several steps at once; ``presses`` of them make a move
    big enough to see in a camera image. Returns the readout before and after.
    """
    slider = _slider(page, label)
    slider.scroll_into_view_if_needed()
    before = slider_readout(page, label)
    handle = slider.locator(".noUi-handle").first
    handle.focus()
    for _ in range(presses):
        handle.press("PageUp")
    page.wait_for_timeout(100)
    return before, slider_readout(page, label)


def widget_image_digests(page):
    """SHA-256 of the bytes behind every ipywidgets.Image in the open notebook, in order."""
    return page.evaluate(
        """async (sel) => {
            const imgs = Array.from(document.querySelectorAll(
                sel + ' .jp-OutputArea-output .jupyter-widgets img, ' +
                sel + ' .jp-OutputArea-output img.widget-image'));
            const unique = Array.from(new Set(imgs));
            const out = [];
            for (const img of unique) {
                const bytes = await (await fetch(img.src)).arrayBuffer();
                const hash = await crypto.subtle.digest('SHA-256', bytes);
                out.push(Array.from(new Uint8Array(hash),
                                    b => b.toString(16).padStart(2, '0')).join(''));
            }
            return out;
        }""",
        NOTEBOOK,
    )


def wait_for_new_images(page, before, timeout=60.0):
    """Wait until some widget image's bytes differ from ``before``; return the new digests."""
    deadline = time.monotonic() + timeout
    now = widget_image_digests(page)
    while time.monotonic() < deadline:
        if len(now) == len(before) and now != before:
            return now
        page.wait_for_timeout(250)
        now = widget_image_digests(page)
    return now


def screenshot(page, path, max_height=16000):
    """Save the whole open notebook as one PNG.

    JupyterLab scrolls the notebook inside its own panel, so Playwright's ``full_page`` alone
    would show only the window; the viewport is stretched to the notebook's height first.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    size = page.viewport_size
    extra = page.evaluate(
        """(sel) => {
            const panel = document.querySelector(sel);
            const scroller = panel && (panel.querySelector('.jp-WindowedPanel-outer') ||
                                       panel.querySelector('.jp-Notebook'));
            return scroller ? scroller.scrollHeight - scroller.clientHeight : 0;
        }""",
        NOTEBOOK,
    )
    height = min(size["height"] + max(extra, 0), max_height)
    page.set_viewport_size({"width": size["width"], "height": height})
    try:
        page.evaluate(
            """(sel) => document.querySelectorAll(sel + ' .jp-WindowedPanel-outer')
                          .forEach(el => { el.scrollTop = 0; })""",
            NOTEBOOK,
        )
        page.wait_for_timeout(500)
        page.screenshot(path=str(path), full_page=True)
    finally:
        page.set_viewport_size(size)
    return path


def save_notebook(page):
    """File ▸ Save Notebook; wait until the document is no longer marked dirty."""
    page.keyboard.press("Control+s")
    page.wait_for_function(
        """() => !document.querySelector('.lm-TabBar-tab.lm-mod-current.jp-mod-dirty')""",
        timeout=30000,
    )
