"""Make ``ltlrl`` (src layout) and the shared ``tests`` helpers importable without an install."""

import sys
from pathlib import Path

_ROOT = Path(__file__).resolve().parent.parent
for _p in (_ROOT / "src", _ROOT):
    if str(_p) not in sys.path:
        sys.path.insert(0, str(_p))

# A shell starts background commands with SIGINT ignored, and Python keeps an ignored
# SIGINT ignored: then no Ctrl-C reaches the tests that send one (in this process, or in
# the ltlrl processes they start, which inherit the disposition). A terminal's Ctrl-C is
# what they test, so that is what they get.
import signal  # noqa: E402

if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)
