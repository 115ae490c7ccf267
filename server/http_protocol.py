"""The HTTP/1.1 protocol the server runs: uvicorn's h11 protocol, except for what it says about a request
its parser refuses (a malformed request line or header, a head over the size limit).

No route, middleware or handler ever sees such a request, so this layer is the only one that can answer
it. uvicorn answers it in plain text ("Invalid HTTP request received.") and logs nothing of why; here it
gets the error envelope every other refusal gets (JSON, code ``malformed_request``, the parser's reason
in the message) and the reason goes to the log, so a client and an operator can both tell what was
wrong. Everything else is uvicorn's.
"""

from __future__ import annotations

import json
import logging
import sys

import h11
from uvicorn.protocols.http.h11_impl import H11Protocol

from core.errors import MalformedRequest
from server.errors import envelope

log = logging.getLogger("roboharness.http")

REASON_CHARS = 200  # of the parser's reason, which may quote the offending bytes


class EnvelopeH11Protocol(H11Protocol):
    """Pass as ``uvicorn.Config(http=EnvelopeH11Protocol)`` (or ``uvicorn.run(..., http=...)``)."""

    def send_400_response(self, msg: str) -> None:
        # uvicorn calls this inside its `except h11.RemoteProtocolError` block (and for an upgrade it cannot
        # serve), so the parser's own error is the exception being handled.
        exc = sys.exc_info()[1]
        reason = str(exc) if isinstance(exc, h11.RemoteProtocolError) and str(exc) else msg.rstrip(".")
        reason = reason[:REASON_CHARS]
        log.warning("refused a request the HTTP parser could not read: %s", reason)
        env, status = envelope(MalformedRequest(f"the HTTP request could not be parsed: {reason}"))
        body = json.dumps(env).encode()
        headers = [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode()),
                   (b"connection", b"close")]
        for event in (h11.Response(status_code=status, headers=headers, reason=b"Bad Request"),
                      h11.Data(data=body), h11.EndOfMessage()):
            self.transport.write(self.conn.send(event))
        self.transport.close()
