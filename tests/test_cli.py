"""The console command lists its subcommands."""
import subprocess
import sys


def test_help_lists_commands():
    result = subprocess.run([sys.executable, "-m", "rss6.cli", "--help"],
                            capture_output=True, text=True, check=True)
    assert "bench" in result.stdout
