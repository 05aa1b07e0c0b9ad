"""``python -m v2i2v``: the same command line as the installed ``v2i2v``."""

from v2i2v.cli import app

if __name__ == "__main__":
    app(prog_name="v2i2v")
