"""Linked-node trajectory memory: SQLite store, faiss indices, encoders, retrieval, statistics."""
