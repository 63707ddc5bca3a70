"""Start Odoriko Studio: python launch_studio.py [--checkpoint DIR] [--smpl-dir DIR] [--host] [--port]."""

from studio.server.launch import main

if __name__ == "__main__":
    raise SystemExit(main())
