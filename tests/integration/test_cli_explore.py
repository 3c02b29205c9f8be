"""``alpc explore`` refuses bad input before it serves anything, and warns about other hosts
(no browser needed).

Oracle: the CLI's contract (exit 2, one line naming the value and what was expected), the
explorer's duration cap of 120 s, and its rule that only the loopback default goes unwarned.
"""
from __future__ import annotations

import socket

from alpc.cli import main


def test_bad_input_exits_2_before_serving(capsys):
    """Unknown set, a duration over the cap, a --set without unit, a port out of range: exit 2 with
    one line each."""
    assert main(["explore", "--no-browser", "--params", "no-such-set"]) == 2
    assert "'no-such-set' is neither a built-in parameter set" in capsys.readouterr().err
    assert main(["explore", "--no-browser", "--duration", "200s"]) == 2
    assert "scenario duration = 200.0 s must be at most 120 s in the explorer (from --duration)" in capsys.readouterr().err
    assert main(["explore", "--no-browser", "--set", "convertor.stroke=2"]) == 2
    assert "convertor.stroke = '2' has no unit" in capsys.readouterr().err
    assert main(["explore", "--no-browser", "--port", "70000"]) == 2
    assert "--port = 70000 must be between 1 and 65535" in capsys.readouterr().err


def test_port_in_use_exits_2(capsys):
    """A port another program holds: exit 2 naming the port, no traceback."""
    with socket.socket() as holder:
        holder.bind(("127.0.0.1", 0))
        holder.listen()
        port = holder.getsockname()[1]
        assert main(["explore", "--no-browser", "--port", str(port), "--duration", "10s"]) == 2
    err = capsys.readouterr().err
    assert f"--port {port}: cannot listen on 127.0.0.1:{port}" in err and "Traceback" not in err


def test_other_host_warns_that_the_page_has_no_authentication(capsys):
    """Oracle: the command's rule: any --host but the loopback default prints the warning before it
    serves. Checked on 127.0.0.2 (still this machine) with the port held, so nothing is served."""
    with socket.socket() as holder:
        holder.bind(("127.0.0.2", 0))
        holder.listen()
        port = holder.getsockname()[1]
        assert main(["explore", "--no-browser", "--host", "127.0.0.2", "--port", str(port), "--duration", "5s"]) == 2
    err = capsys.readouterr().err
    assert "listening on 127.0.0.2" in err and "it has no authentication" in err
    with socket.socket() as holder:  # the default host, up to the same point (serving): no warning
        holder.bind(("127.0.0.1", 0))
        holder.listen()
        port = holder.getsockname()[1]
        assert main(["explore", "--no-browser", "--port", str(port), "--duration", "5s"]) == 2
    err = capsys.readouterr().err
    assert "cannot listen on 127.0.0.1" in err and "no authentication" not in err
