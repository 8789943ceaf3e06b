"""Self-contained HTML of a meshcat scene, compressed so Baxter's meshes fit a mail attachment.

:meth:`meshcat.Visualizer.static_html` inlines meshcat's viewer and every scene command as a
base64 ``data:`` URL (about 42 MB for the arm scene: the Collada meshes are text). This module
takes that page and gzips each command, and replaces the independent ``fetch`` calls by one
loop that inflates them in order with the browser's ``DecompressionStream`` (Chrome 80,
Firefox 113, Safari 16.4) and hands them to the viewer. The page needs nothing but a browser:
no server, no network.
"""

from __future__ import annotations

import base64
import os
import re
import zlib

import meshcat

from sa_arm.atomic import write_text
from sa_arm.errors import SaArmError

_COMMAND = re.compile(
    r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]*)"\)\s*'
    r"\.then\(res => res\.arrayBuffer\(\)\)\s*"
    r"\.then\(buffer => viewer\.handle_command_bytearray\(new Uint8Array\(buffer\)\)\);"
)
GZIP_LEVEL = 3
"""zlib level of the embedded commands (3: nearly the size of 9 at a third of the time)."""

_LOADER = """
(async function () {
  const commands = document.querySelectorAll('script[type="application/x-sa-arm-command"]');
  for (const el of commands) {
    const response = await fetch("data:application/octet-stream;base64," + el.textContent);
    const inflated = response.body.pipeThrough(new DecompressionStream("gzip"));
    const bytes = new Uint8Array(await new Response(inflated).arrayBuffer());
    viewer.handle_command_bytearray(bytes);
  }
  document.body.setAttribute("data-sa-arm-loaded", String(commands.length));
})();
"""


class HtmlExportError(SaArmError, RuntimeError):
    """meshcat's static page did not have the expected layout."""


def _gzip(data: bytes, level: int) -> bytes:
    c = zlib.compressobj(level, zlib.DEFLATED, 16 + zlib.MAX_WBITS)  # gzip container
    return c.compress(data) + c.flush()


def compress_static_html(html: str, level: int = GZIP_LEVEL) -> str:
    """meshcat's static page with every command gzipped and loaded in order.

    Raises:
        HtmlExportError: the page has no meshcat commands in the expected form.
    """
    blobs = _COMMAND.findall(html)
    if not blobs:
        raise HtmlExportError("static_html: no meshcat commands found (meshcat version?)")
    tags = "".join(
        '<script type="application/x-sa-arm-command">'
        + base64.b64encode(_gzip(base64.b64decode(b), level)).decode("ascii")
        + "</script>\n"
        for b in blobs
    )
    stripped = _COMMAND.sub("", html)
    marker = '<script id="embedded-json"></script>'
    if marker not in stripped:
        raise HtmlExportError("static_html: no embedded-json marker (meshcat version?)")
    return stripped.replace(marker, tags + "<script>" + _LOADER + "</script>\n" + marker)


def write_html(vis: meshcat.Visualizer, path: str | os.PathLike[str], compress: bool = True) -> int:
    """Write the self-contained page of ``vis``'s scene atomically; returns its size [bytes]."""
    html = vis.static_html()
    if compress:
        html = compress_static_html(html)
    return write_text(path, html).stat().st_size
