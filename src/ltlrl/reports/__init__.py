"""Figures and reports (read-only consumers of models, analysis and learning results)."""
