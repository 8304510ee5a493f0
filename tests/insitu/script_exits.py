# A legacy Catalyst script that calls sys.exit(0) as it is imported, for the
# insitu_script_sys_exit test: the run must not end quietly with exit code 0; it stops with
# exit code 2 on every rank, naming this file and line 7.
import sys

print("script_exits.py: about to leave")
sys.exit(0)  # line 7: the mistake
