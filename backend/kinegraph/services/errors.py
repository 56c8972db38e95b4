"""``ServiceError``: a service's refusal, with the status the API answers and a message code.

Services never import HTTP code; they raise this, and ``api/errors.py`` answers it like the API's
own ``ApiError`` (a subclass that adds headers and extra fields of the answer).
"""

from __future__ import annotations

from typing import Any


class ServiceError(Exception):
    """A refusal: ``status`` (the HTTP answer, 4xx) and ``detail``, the English sentence.

    With ``code`` (a key of ``kinegraph.messages.CODES``) and its ``params`` the answer also holds
    ``code`` and ``params``, which the editor renders in the author's language; ``detail`` is then
    the code's English unless given.
    """

    def __init__(self, status: int, detail: str | None = None, *, code: str | None = None,
                 params: dict[str, Any] | None = None) -> None:
        from kinegraph.messages import CODES, text

        if code is not None and code not in CODES:
            raise KeyError(f"unknown message code {code!r}")
        params = dict(params or {})
        if detail is None:
            detail = text(code, **params) if code else "error"
        super().__init__(detail)
        self.status, self.detail = status, detail
        self.code, self.params = code, params
        self.headers: dict[str, str] | None = None
        self.extra: dict[str, Any] = {}
