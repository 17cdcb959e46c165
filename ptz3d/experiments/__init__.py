"""The papers' experimental protocols: scene generators, runners, tables and plots."""
