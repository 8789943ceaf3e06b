"""Self-contained HTML of a meshcat scene, compressed so Baxter's meshes fit a mail attachment.

:meth:`meshcat.Visualizer.static_html` inlines meshcat's viewer and every scene command as a
base64 ``data:`` URL (about 42 MB for the arm scene: the Collada meshes are text), each loaded
by an independent ``fetch`` (so in no guaranteed order), and the animation first: meshcat keeps
it on the root node and walks the tree root first. This module takes that page, gzips each
command (unless asked not to), puts ``set_animation`` after every other command, and replaces
the ``fetch`` calls by one loop that inflates them in that order with the browser's
``DecompressionStream`` (Chrome 80, Firefox 113, Safari 16.4) and hands them to the viewer. The
animation therefore starts only once the whole scene is loaded, and no transform loaded later
overwrites a pose it has set. The page needs nothing but a browser: no server, no network.
"""

from __future__ import annotations

import base64
import os
import re
import zlib

import meshcat
import umsgpack

from sa_arm.atomic import write_text
from sa_arm.errors import SaArmError

_COMMAND = re.compile(
    r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]*)"\)\s*'
    r"\.then\(res => res\.arrayBuffer\(\)\)\s*"
    r"\.then\(buffer => viewer\.handle_command_bytearray\(new Uint8Array\(buffer\)\)\);"
)
GZIP_LEVEL = 3
"""zlib level of the embedded commands (3: nearly the size of 9 at a third of the time)."""
ANIMATION = "set_animation"
"""meshcat's command type of an animation (msgpack field ``type``)."""
_HEADER_BYTES = 64
"""A command's ``type`` is among its first bytes (meshcat packs it as the first map entry)."""
LOADED_ATTRIBUTE = "data-sa-arm-loaded"
"""Attribute of ``<body>`` set to the number of commands once all are loaded."""

_LOADER = """
(async function () {
  const commands = document.querySelectorAll('script[type="application/x-sa-arm-command"]');
  for (const el of commands) {
    const response = await fetch("data:application/octet-stream;base64," + el.textContent);
    const body = el.dataset.encoding === "gzip"
      ? response.body.pipeThrough(new DecompressionStream("gzip")) : response.body;
    const bytes = new Uint8Array(await new Response(body).arrayBuffer());
    viewer.handle_command_bytearray(bytes);
  }
  document.body.setAttribute("LOADED_ATTRIBUTE", String(commands.length));
})();
""".replace("LOADED_ATTRIBUTE", LOADED_ATTRIBUTE)


class HtmlExportError(SaArmError, RuntimeError):
    """meshcat's static page did not have the expected layout."""


def _gzip(data: bytes, level: int) -> bytes:
    c = zlib.compressobj(level, zlib.DEFLATED, 16 + zlib.MAX_WBITS)  # gzip container
    return c.compress(data) + c.flush()


def command_type(blob: bytes) -> str:
    """The ``type`` of a msgpack-encoded meshcat command (decoded only if it may be an
    animation: a mesh command is megabytes)."""
    if ANIMATION.encode() not in blob[:_HEADER_BYTES]:
        return "other"
    return str(umsgpack.unpackb(blob).get("type", "other"))


def animations_last(blobs: list[bytes]) -> list[bytes]:
    """``blobs`` with every ``set_animation`` command moved after the others (each group in
    its original order)."""
    is_anim = [command_type(b) == ANIMATION for b in blobs]
    return [b for b, a in zip(blobs, is_anim) if not a] + [b for b, a in zip(blobs, is_anim) if a]


def compress_static_html(html: str, level: int | None = GZIP_LEVEL) -> str:
    """meshcat's static page with its commands loaded in order, the animation last.

    Args:
        html: The page of :meth:`meshcat.Visualizer.static_html`.
        level: zlib level of the embedded commands; None embeds them uncompressed.

    Raises:
        HtmlExportError: the page has no meshcat commands in the expected form.
    """
    blobs = [base64.b64decode(b) for b in _COMMAND.findall(html)]
    if not blobs:
        raise HtmlExportError("static_html: no meshcat commands found (meshcat version?)")
    encoding = "raw" if level is None else "gzip"
    tags = "".join(
        f'<script type="application/x-sa-arm-command" data-encoding="{encoding}">'
        + base64.b64encode(b if level is None else _gzip(b, level)).decode("ascii")
        + "</script>\n"
        for b in animations_last(blobs)
    )
    stripped = _COMMAND.sub("", html)
    marker = '<script id="embedded-json"></script>'
    if marker not in stripped:
        raise HtmlExportError("static_html: no embedded-json marker (meshcat version?)")
    return stripped.replace(marker, tags + "<script>" + _LOADER + "</script>\n" + marker)


def write_html(vis: meshcat.Visualizer, path: str | os.PathLike[str], compress: bool = True) -> int:
    """Write the self-contained page of ``vis``'s scene atomically; returns its size [bytes].

    With ``compress`` False the commands are embedded as they are (no gzip), still loaded in
    order with the animation last."""
    html = compress_static_html(vis.static_html(), GZIP_LEVEL if compress else None)
    return write_text(path, html).stat().st_size
