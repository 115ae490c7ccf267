"""Composition root: settings, CLI, the MCP adapter and the HTTP adapter.

The only package that imports mcp / fastapi / uvicorn.
"""
