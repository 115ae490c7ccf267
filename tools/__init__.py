"""The tool registry and every tool: one pydantic Input model, one Result model, one handler each.

No transport code here: `server/` adapts the registry to MCP and HTTP.
"""
