"""The comparison servers of `roboharness bench server`, runnable in their own process.

* ``bare``: a bare SDK ``MCPServer`` (no RoboHarness code in the request path) with one trivial tool —
  the issue's yardstick — and, when given payloads, the light tools under their own names and
  argument lists, each answering a precomputed result of the same pydantic result model. The second
  kind separates what the harness adds from what a larger answer costs any server and client
  (encoding, the client's output-schema validation).
* ``adapter``: the trivial tool registered in a ToolRegistry and served by RoboHarnessMCP (and, over
  HTTP, the FastAPI app with its guards): what the server layer itself adds.

    python -m lab.bench.server_peers --bare stdio | --bare http PORT | --adapter stdio | --adapter http PORT

Payloads travel in the environment variable ``ROBOHARNESS_BENCH_PAYLOADS`` (JSON: tool -> result).
"""

from __future__ import annotations

import json
import os
import sys
from typing import Any

from server.services import build_context
from server.settings import Settings

# The result models only (the SDK reads a tool's output schema from its return annotation, which must
# resolve at module level); no RoboHarness code runs in the bare server's request path.
from tools.card_tools import GetPolicyCardResult
from tools.registry import ToolRegistry, tool
from tools.session_tools import ListTasksResult

PAYLOADS_ENV = "ROBOHARNESS_BENCH_PAYLOADS"


def bare_server(payloads: dict[str, dict[str, Any]] | None = None) -> Any:
    from mcp.server.mcpserver import MCPServer

    bare = MCPServer("bare", log_level="WARNING")

    @bare.tool()
    def trivial(n: int = 0) -> int:
        """Return n."""
        return n

    payloads = payloads if payloads is not None else json.loads(os.environ.get(PAYLOADS_ENV, "{}"))
    if "list_tasks" in payloads:
        tasks = ListTasksResult.model_validate(payloads["list_tasks"])

        @bare.tool(name="list_tasks")
        def list_tasks(suite: str, limit: int = 200) -> ListTasksResult:
            """The same answer as RoboHarness's list_tasks, precomputed."""
            return tasks

    if "get_policy_card" in payloads:
        card = GetPolicyCardResult.model_validate(payloads["get_policy_card"])

        @bare.tool(name="get_policy_card")
        def get_policy_card(name: str) -> GetPolicyCardResult:
            """The same answer as RoboHarness's get_policy_card, precomputed."""
            return card

    return bare


def adapter_server() -> Any:
    """The bare server's trivial tool, but registered in a ToolRegistry and served by RoboHarnessMCP:
    isolates what the adapter adds from what a real tool's payload and schema cost."""
    from pydantic import BaseModel, Field

    from server.mcp_app import RoboHarnessMCP

    class TrivialInput(BaseModel):
        n: int = Field(default=0, description="a number")

    class TrivialResult(BaseModel):
        result: int = Field(description="the same number")

    @tool("trivial", "session", TrivialInput, TrivialResult, read_only=True)
    def trivial(inp: TrivialInput, ctx: Any) -> TrivialResult:
        """Return n."""
        return TrivialResult(result=inp.n)

    return RoboHarnessMCP(ToolRegistry([trivial]), build_context(Settings()))


def serve(kind: str, argv: list[str]) -> None:
    if kind == "--bare":
        server = bare_server()
        if argv[0] == "stdio":
            server.run("stdio")
        else:
            server.run("streamable-http", host="127.0.0.1", port=int(argv[1]))
        return
    mcp = adapter_server()
    if argv[0] == "stdio":
        mcp.run("stdio")
        return
    import uvicorn

    from server.http_app import create_app
    from server.http_protocol import EnvelopeH11Protocol

    uvicorn.run(create_app(mcp, Settings()), host="127.0.0.1", port=int(argv[1]), log_level="warning",
                http=EnvelopeH11Protocol)


if __name__ == "__main__":
    if len(sys.argv) >= 3 and sys.argv[1] in ("--bare", "--adapter"):
        serve(sys.argv[1], sys.argv[2:])
