"""Tests of ltlrl.models."""
