"""meshcat's static HTML with every mesh file embedded once, compressed.

meshcat's server writes its scene as one base64 msgpack command per object, each carrying its
own copy of the mesh file (a Collada text, an STL's bytes, a texture as a data URL): a robot and
its translucent ghost hold every mesh twice, and base64 adds a third on top. Here the commands
stay as they were (the same ``data:application/octet-binary;base64,...`` blobs, in the same
order), except that every large string, byte string or typed array in them is moved to a
table, once per distinct content, gzip-compressed, and put back by the page (the browser's
``DecompressionStream``) before meshcat sees the command. The commands are handled one after
the other, in the order the server wrote them.
"""

from __future__ import annotations

import base64
import gzip
import hashlib
import json
import re
from typing import Any

__all__ = ["share_assets", "ASSET_KEY", "MIN_SHARED_BYTES"]

#: Key of the map that stands for a moved string or byte string in a command.
ASSET_KEY = "flexchain_asset"
#: Strings and byte strings at least this long (bytes) go to the shared table.
MIN_SHARED_BYTES = 2048

_BLOB = re.compile(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]*)"\)\s*'
                   r'\.then\(res => res\.arrayBuffer\(\)\)\s*'
                   r'\.then\(buffer => viewer\.handle_command_bytearray\('
                   r'new Uint8Array\(buffer\)\)\);')
_PREFIX = "data:application/octet-binary;base64,"
#: msgpack extension codes of the typed arrays meshcat sends (its ``threejs_type``): Uint8,
#: Int32, Uint32 and Float32 arrays (an STL file's bytes, a triangle mesh's vertices).
_TYPED_ARRAYS = {0x12: "Uint8Array", 0x15: "Int32Array", 0x16: "Uint32Array",
                 0x17: "Float32Array"}

_LOADER = """
(function () {
  const assets = %(assets)s;
  const commands = %(commands)s;
  const typed = {18: Uint8Array, 21: Int32Array, 22: Uint32Array, 23: Float32Array};
  async function unpack(entry) {
    const bytes = Uint8Array.from(atob(entry[1]), c => c.charCodeAt(0));
    const stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream("gzip"));
    const buffer = await new Response(stream).arrayBuffer();
    if (entry[0] === "text") return new TextDecoder().decode(buffer);
    return entry[0] === "bytes" ? new Uint8Array(buffer) : new typed[entry[0]](buffer);
  }
  function restore(node, table) {
    if (node === null || typeof node !== "object" || ArrayBuffer.isView(node)) return node;
    if (Object.keys(node).length === 1 && node["%(key)s"] !== undefined) {
      return table[node["%(key)s"]];
    }
    for (const k of Object.keys(node)) node[k] = restore(node[k], table);
    return node;
  }
  Promise.all(assets.map(unpack)).then(async table => {
    const handle = viewer.handle_command.bind(viewer);
    viewer.handle_command = cmd => handle(restore(cmd, table));
    for (const c of commands) {
      const res = await fetch(c);
      viewer.handle_command_bytearray(new Uint8Array(await res.arrayBuffer()));
    }
  });
})();
"""


def share_assets(html: str) -> str:
    """meshcat's static HTML with each distinct mesh file (or texture) embedded once.

    Parameters
    ----------
    html : str
        The HTML meshcat's server gives (``meshcat.Visualizer.static_html()``).

    Returns
    -------
    str
        The same scene, its large strings, byte strings and typed arrays (>=
        :data:`MIN_SHARED_BYTES` bytes) gzip-compressed in one table that every command refers
        to. HTML that holds no meshcat
        command is returned as it is.
    """
    import umsgpack

    blobs = list(_BLOB.finditer(html))
    if not blobs:
        return html
    table: list[list[str | int]] = []
    index: dict[tuple[str | int, bytes], int] = {}

    def move(value: Any) -> Any:
        if isinstance(value, dict):
            return {k: move(v) for k, v in value.items()}
        if isinstance(value, list):
            return [move(v) for v in value]
        if isinstance(value, umsgpack.Ext) and value.type in _TYPED_ARRAYS \
                and len(value.data) >= MIN_SHARED_BYTES:
            kind: str | int = value.type
            raw = value.data
        elif isinstance(value, (str, bytes)) and len(value) >= MIN_SHARED_BYTES:
            kind = "text" if isinstance(value, str) else "bytes"
            raw = value.encode("utf-8") if isinstance(value, str) else value
        else:
            return value
        key = (kind, hashlib.sha256(raw).digest())
        if key not in index:
            index[key] = len(table)
            packed = gzip.compress(raw, compresslevel=1, mtime=0)
            table.append([kind, base64.b64encode(packed).decode("ascii")])
        return {ASSET_KEY: index[key]}

    commands = []
    for blob in blobs:
        command = umsgpack.unpackb(base64.b64decode(blob.group(1)))
        packed = umsgpack.packb(move(command))
        commands.append(_PREFIX + base64.b64encode(packed).decode("ascii"))
    loader = _LOADER % {"assets": json.dumps(table, separators=(",", ":")),
                        "commands": json.dumps(commands, separators=(",\n", ":")),
                        "key": ASSET_KEY}
    # anything between the commands (whitespace today) is kept, after the loader
    between = "".join(html[a.end():b.start()] for a, b in zip(blobs[:-1], blobs[1:], strict=True))
    return html[:blobs[0].start()] + loader + between + html[blobs[-1].end():]
