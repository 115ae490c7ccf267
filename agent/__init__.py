"""The deterministic scripted agent (an MCP client) and the evaluation runner.

It talks to the server only through an MCP client session; it never imports `tools`.
"""
