"""Self-evolution (paper §3.3, App. B.3): parameter tuning, metadata update, policy adaptation and
harness refinement — each proposed through a tool, validated on paired seeds, kept only if it does
not reduce success, and reversible."""
