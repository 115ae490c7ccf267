"""The loop-driven stdio transport (server/stdio.py): line framing, flow control, the fd claim."""

from __future__ import annotations

import asyncio
import json
import os
import subprocess
import sys
import tempfile

import pytest

from server.stdio import LineReader, pipe_like
from tests.server.helpers import ROOT


def _lines(chunks: list[bytes]) -> list[str]:
    async def main() -> list[str]:
        reader = asyncio.StreamReader()
        for c in chunks:
            reader.feed_data(c)
        reader.feed_eof()
        return [line async for line in LineReader(reader)]

    return asyncio.run(main())


def test_line_reader_splits_across_chunks_and_keeps_a_last_unterminated_line():
    assert _lines([b"a\nb", b"c\n", b"", b"d"]) == ["a\n", "bc\n", "d"]
    assert _lines([b"one\ntwo\n"]) == ["one\n", "two\n"]
    assert _lines([]) == []


def test_line_reader_has_no_line_length_limit_and_replaces_bad_utf8():
    big = b"x" * 300_000
    chunks = [big[i:i + 7000] for i in range(0, len(big), 7000)] + [b"\n\xff\xfe\n"]
    out = _lines(chunks)
    assert out[0] == "x" * 300_000 + "\n"
    assert out[1] == "\ufffd\ufffd\n"


def test_pipe_like_accepts_pipes_and_refuses_regular_files():
    r, w = os.pipe()
    try:
        assert pipe_like(r) and pipe_like(w)
    finally:
        os.close(r)
        os.close(w)
    with tempfile.TemporaryFile() as f:
        assert not pipe_like(f.fileno())


CHILD = r"""
import asyncio, os, sys
from server.stdio import loop_pipes, native_stdio_possible

async def main():
    assert native_stdio_possible()
    async with loop_pipes() as (lines, out):
        print("stray print", flush=True)  # fd 1 is diverted to stderr while serving
        os.write(1, b"stray write\n")
        async for line in lines:
            await out.write(line.upper())
            await out.flush()
    # restored: fd 1 is the wire again, blocking as it was
    assert os.get_blocking(1) and os.get_blocking(0)
    os.write(1, b"after\n")

asyncio.run(main())
"""


def test_served_pipes_echo_large_lines_divert_stray_output_and_restore_the_fds():
    big = "y" * 1_000_000  # far above the 64 KB pipe buffer: the writer must wait for the reader
    payload = f"hello\n{big}\nlast".encode()
    proc = subprocess.run([sys.executable, "-c", CHILD], input=payload, capture_output=True, cwd=ROOT, timeout=60,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert proc.returncode == 0, proc.stderr.decode()[-2000:]
    assert proc.stdout == f"HELLO\n{big.upper()}\nLASTafter\n".encode()
    assert b"stray print" in proc.stderr and b"stray write" in proc.stderr


def test_a_server_whose_stdin_is_a_file_falls_back_to_the_sdk_transport(tmp_path):
    """Not a pipe: the thread-based SDK transport reads it (and the fd is never made non-blocking)."""
    requests = tmp_path / "requests.jsonl"
    requests.write_text('{"jsonrpc":"2.0","id":1,"method":"initialize","params":{"protocolVersion":"2025-11-25",'
                        '"capabilities":{},"clientInfo":{"name":"t","version":"1"}}}\n')
    code = ("import sys; from server.stdio import native_stdio_possible; import asyncio\n"
            "async def m(): return native_stdio_possible()\n"
            "print(asyncio.run(m()))")
    with requests.open("rb") as f:
        proc = subprocess.run([sys.executable, "-c", code], stdin=f, capture_output=True, cwd=ROOT, timeout=60,
                              env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert proc.stdout.strip() == b"False"
    env = {**os.environ, "PYTHONPATH": str(ROOT), "ROBOHARNESS_HOME": str(tmp_path / "home"),
           "ROBOHARNESS_FAKE_SIM": "1", "PYTHONHASHSEED": "0"}
    with requests.open("rb") as f:
        served = subprocess.run([sys.executable, "-m", "cli.main", "serve", "--stdio"], stdin=f,
                                capture_output=True, cwd=ROOT, timeout=120, env=env)
    assert served.returncode == 0, served.stderr.decode()[-2000:]
    assert b'"serverInfo"' in served.stdout and b'"roboharness"' in served.stdout


MALFORMED = (b'{not json\n'
             b'{"jsonrpc":"2.0","id":7,"method":42}\n'
             b'[1, 2\n'
             b'{"jsonrpc":"2.0","id":1,"method":"initialize","params":{"protocolVersion":"2025-11-25",'
             b'"capabilities":{},"clientInfo":{"name":"t","version":"1"}}}\n')


@pytest.mark.parametrize("via", ["pipe", "file"])
def test_a_malformed_line_gets_its_json_rpc_error_and_the_server_goes_on(via, tmp_path):
    """Not JSON: -32700 with id null; JSON that is no JSON-RPC message: -32600 with its id. The next
    line (an initialize) is still answered — over the loop-driven pipes and the SDK's file transport."""
    env = {**os.environ, "PYTHONPATH": str(ROOT), "ROBOHARNESS_HOME": str(tmp_path / "home"),
           "ROBOHARNESS_FAKE_SIM": "1", "PYTHONHASHSEED": "0"}
    cmd = [sys.executable, "-m", "cli.main", "serve", "--stdio"]
    if via == "pipe":
        served = subprocess.run(cmd, input=MALFORMED, capture_output=True, cwd=ROOT, timeout=120, env=env)
    else:
        requests = tmp_path / "requests.jsonl"
        requests.write_bytes(MALFORMED)
        with requests.open("rb") as f:
            served = subprocess.run(cmd, stdin=f, capture_output=True, cwd=ROOT, timeout=120, env=env)
    replies = [json.loads(line) for line in served.stdout.splitlines() if line.strip()]
    errors = [(r.get("id"), r["error"]["code"]) for r in replies if "error" in r]
    assert errors == [(None, -32700), (7, -32600), (None, -32700)], replies
    assert any(r.get("id") == 1 and "serverInfo" in r.get("result", {}) for r in replies)
