"""Runs the same Typer app as the installed ``v2i2v`` command: ``python cli.py simulate ...``."""

from v2i2v.cli import app

if __name__ == "__main__":
    app()
