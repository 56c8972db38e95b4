"""Security headers: a Content-Security-Policy on every HTML page, and nosniff, no framing and no
referrer on every answer (issue 13, case 10).

The editor keeps its token in ``localStorage``, so a script injected into a page, or a page that
frames the editor, could use it. The policy allows exactly what the editor, the viewer and
``/docs`` use, all from this server:

- scripts from this origin, plus each page's inline ``<script>`` blocks by their SHA-256 (the
  import maps of frontend/index.html and viewer/index.html, the start-up block of /docs): hashed
  from the file as served, so editing a page needs no change here; no ``'unsafe-inline'``, no
  ``eval``;
- styles from this origin, plus by hash the page's own ``<style>`` blocks and the one stylesheet
  a library injects (``LIBRARY_STYLES``: cytoscape's, for the editor's graph); scripts may still set
  ``element.style``, which CSP does not restrict;
- images from this origin, ``data:`` (Swagger UI's icons) and ``blob:`` (the QR code the editor
  fetches with its token and shows through an object URL);
- fetch/XHR to this origin only (the API; share packages);
- workers from this origin (the viewer's decode worker, its service worker) and ``blob:``;
- no plugins (``object-src 'none'``), ``<base>`` and form targets on this origin only, and no
  framing by anyone (``frame-ancestors 'none'``, with ``X-Frame-Options: DENY`` for old browsers).

``SecurityHeadersMiddleware`` adds ``X-Content-Type-Options: nosniff`` and
``Referrer-Policy: no-referrer`` (a viewer URL carries its share token) to every answer, and to
an HTML answer that has no policy of its own (a file under frontend/node_modules, say) the same
policy with no inline script allowed.
"""

from __future__ import annotations

import base64
import hashlib
import re
from functools import lru_cache
from pathlib import Path

from fastapi.responses import Response

_INLINE_SCRIPT = re.compile(r"<script\b(?![^>]*\bsrc\s*=)[^>]*>(.*?)</script\s*>", re.IGNORECASE | re.DOTALL)
_INLINE_STYLE = re.compile(r"<style\b[^>]*>(.*?)</style\s*>", re.IGNORECASE | re.DOTALL)

#: the text of ``<style>`` elements that libraries the pages load insert at run time: cytoscape
#: (frontend/node_modules/cytoscape, BaseRenderer.init) puts this one in the editor's head
LIBRARY_STYLES = (".__________cytoscape_container { position: relative; }",)

#: headers of every answer
COMMON = {"X-Content-Type-Options": "nosniff", "Referrer-Policy": "no-referrer"}


def source_hash(text: str) -> str:
    """The CSP source expression (``'sha256-…'``) allowing an inline block of exactly ``text``."""
    return "'sha256-" + base64.b64encode(hashlib.sha256(text.encode("utf-8")).digest()).decode("ascii") + "'"


def inline_script_hashes(html: str) -> list[str]:
    """CSP source expressions of the inline ``<script>`` blocks of ``html``."""
    return sorted({source_hash(body) for body in _INLINE_SCRIPT.findall(html)})


def inline_style_hashes(html: str) -> list[str]:
    """CSP source expressions of the ``<style>`` blocks of ``html``."""
    return sorted({source_hash(body) for body in _INLINE_STYLE.findall(html)})


def content_security_policy(script_hashes: list[str] | tuple[str, ...] = (),
                            style_hashes: list[str] | tuple[str, ...] = ()) -> str:
    """The policy of an HTML page whose inline scripts and styles have these hashes."""
    script = " ".join(["'self'", *script_hashes])
    style = " ".join(["'self'", *sorted({*style_hashes, *(source_hash(t) for t in LIBRARY_STYLES)})])
    return "; ".join([
        "default-src 'self'",
        f"script-src {script}",
        f"style-src {style}",
        "img-src 'self' data: blob:",
        "font-src 'self' data:",
        "connect-src 'self'",
        "worker-src 'self' blob:",
        "manifest-src 'self'",
        "media-src 'self' blob:",
        "object-src 'none'",
        "base-uri 'self'",
        "form-action 'self'",
        "frame-ancestors 'none'",
    ])


def page_headers(html: str) -> dict[str, str]:
    """The security headers of one HTML page (its inline scripts allowed by hash)."""
    policy = content_security_policy(inline_script_hashes(html), inline_style_hashes(html))
    return {"Content-Security-Policy": policy, "X-Frame-Options": "DENY"}


@lru_cache(maxsize=32)
def _read_page(path: str, mtime_ns: int, size: int) -> tuple[bytes, dict[str, str]]:
    data = Path(path).read_bytes()
    return data, page_headers(data.decode("utf-8", errors="replace"))


def html_page(path: Path, headers: dict[str, str] | None = None) -> Response:
    """An HTML file as an answer with its policy (read again whenever the file changes)."""
    st = path.stat()
    data, sec = _read_page(str(path), st.st_mtime_ns, st.st_size)
    return Response(data, media_type="text/html; charset=utf-8", headers={**(headers or {}), **sec})


class SecurityHeadersMiddleware:
    """Adds ``COMMON`` to every HTTP answer, and the default policy to HTML answers without one."""

    def __init__(self, app) -> None:
        self.app = app
        self._default = [(b"content-security-policy", content_security_policy().encode()),
                         (b"x-frame-options", b"DENY")]
        self._common = [(k.lower().encode(), v.encode()) for k, v in COMMON.items()]

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)

        async def sending(message):
            if message["type"] == "http.response.start":
                headers = list(message.get("headers", []))
                names = {k.lower() for k, _ in headers}
                headers += [(k, v) for k, v in self._common if k not in names]
                ctype = next((v for k, v in headers if k.lower() == b"content-type"), b"")
                if ctype.lower().startswith(b"text/html") and b"content-security-policy" not in names:
                    headers += [(k, v) for k, v in self._default if k not in names]
                message = {**message, "headers": headers}
            await send(message)

        await self.app(scope, receive, sending)
