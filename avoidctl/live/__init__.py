"""The live loop and what only it needs: the fixed-rate clock, hot reload, the briefing and
the live view."""
