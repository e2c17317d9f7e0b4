"""``sensgrip serve --twin ... --modbus URL``: the Robotiq 2F-85 register map in front of the twin.

::

    sensgrip serve --twin [--design nylon] [--diameter-mm 92] [--seed N] [--disk-stiffness-n-per-m K]
        [--calibration FILE]
        --modbus tcp://127.0.0.1:5020 | rtu+tcp://HOST:PORT | rtu:///dev/ttyX?baud=115200
        [--device-id 9] [--speedup 1] [--watchdog-s 0] [--max-request-rate 5000] [--duration-s S]
        [--log OUT] [--mcap OUT.mcap]

The twin (:class:`~sensgrip.twin.stepper.StepTwin`), the monitor and the grasp controller run
behind the server (:mod:`sensgrip.online.modbus`); docs/robot-interface.md has the register
table.  Without ``--calibration`` the stage is first calibrated on the same twin (Experiment 1,
a few seconds).  The log (stderr) says what the server does and every refused request.  SIGTERM
(what ``kill``, systemd and ``docker stop`` send), SIGINT (Ctrl-C) or ``--duration-s`` stop it
cleanly: the event loop takes the signal (``loop.add_signal_handler``), ends the server, stops
the control loop, closes the live log, and ``--log`` then writes the run (measured channels and
the twin's truth), whole (a temporary file, then ``os.replace``); the exit code is 0.  The
CLI's own handlers are back in place for that write, so a second SIGTERM or Ctrl-C there leaves
no file rather than a partial one (exit 143 / 130, :mod:`sensgrip.cli.main`).  Needs
``pip install 'sensgrip[robot]'``.
"""

from __future__ import annotations

import asyncio
import dataclasses
import logging
import math
import signal
from pathlib import Path

import click

from sensgrip.cli._common import OUTPUT_PATH, check_outputs
from sensgrip.units import MM

__all__ = ["STOP_SIGNALS", "serve"]

#: signals that stop the server cleanly, the run log written (module notes)
STOP_SIGNALS = (signal.SIGTERM, signal.SIGINT)


@click.command("serve")
@click.option("--twin", is_flag=True, help="Serve the digital twin (the only plant available here).")
@click.option("--modbus", "url", required=True, metavar="URL",
              help="tcp://HOST:PORT, rtu+tcp://HOST:PORT (RTU frames over TCP) or rtu:///dev/ttyX?baud=115200.")
@click.option("--design", default="nylon", show_default=True, metavar="NAME|FILE", help="Gripper design.")
@click.option("--diameter-mm", "diameter_mm", default=92.0, show_default=True, type=float,
              help="Disk diameter [mm] (the object in the twin).")
@click.option("--seed", default=0, show_default=True, type=click.IntRange(min=0), help="Seed of the twin.")
@click.option("--disk-stiffness-n-per-m", "disk_stiffness", default=None, type=float,
              help="Contact stiffness of the disk [N/m] (a compliant object; default the twin's 3e4 N/m), as grasp has.")
@click.option("--calibration", "calibration_path", default=None, type=click.Path(exists=True, dir_okay=False,
              path_type=Path), help="Force calibration file (default: calibrate on the twin first).")
@click.option("--device-id", default=9, show_default=True, type=click.IntRange(0, 247),
              help="Modbus device id answered (the 2F-85's is 9; 0 answers any).")
@click.option("--speedup", default=1.0, show_default=True, type=float, help="Twin seconds per wall-clock second.")
@click.option("--watchdog-s", "watchdog_s", default=0.0, show_default=True, type=float,
              help="No request for this long during a motion or a grip stops safe [s]; 0 is off.")
@click.option("--max-request-rate", "max_request_rate", default=5000.0, show_default=True, type=float,
              help="Requests/s one connection is answered at; faster clients get their answers delayed to it "
                   "(exception 06 'busy' only beyond 1 s of waiting requests); 0 no limit.")
@click.option("--duration-s", "duration_s", default=None, type=float, help="Stop after this many wall-clock seconds.")
@click.option("--log", "log_path", default=None, type=OUTPUT_PATH,
              help="At the end, write the run to this log file (.csv, .mat, .npz, .mcap).")
@click.option("--mcap", "mcap_path", default=None, type=OUTPUT_PATH,
              help="Stream a live log to this MCAP file (.mcap, Foxglove); needs sensgrip[mcap].")
@click.option("--quiet", is_flag=True, help="Log warnings and errors only.")
def serve(twin: bool, url: str, design: str, diameter_mm: float, seed: int, disk_stiffness: float | None,
          calibration_path: Path | None,
          device_id: int, speedup: float, watchdog_s: float, max_request_rate: float, duration_s: float | None,
          log_path: Path | None,
          mcap_path: Path | None, quiet: bool) -> None:
    """Expose the Robotiq 2F-85 Modbus register map with the twin, the monitor and the controller behind it."""
    if not twin:
        raise click.UsageError("only --twin is available: a hardware plant is not built yet")
    from sensgrip.backends.twin import TwinBackend
    from sensgrip.errors import InputError
    from sensgrip.estimation.calibration_file import calibrate_log, read_calibration
    from sensgrip.experiments import Calibration, run
    from sensgrip.io import write_log
    from sensgrip.io.formats import WRITERS
    from sensgrip.mechanics import GripperModel
    from sensgrip.online import Monitor
    from sensgrip.online.controller import grasp_monitor_config
    from sensgrip.online.emulator import EmulatorSettings, RobotiqEmulator
    from sensgrip.online.modbus import GripperServer, parse_endpoint, require_pymodbus
    from sensgrip.online.robotiq import RobotiqScale
    from sensgrip.twin.imperfections import Imperfections
    from sensgrip.twin.stepper import StepTwin

    # outputs first, as every command: the log writer refused --log run.txt only at the end, after the session
    check_outputs({"--log": (log_path, WRITERS), "--mcap": (mcap_path, {".mcap"})},
                  inputs={"--calibration": calibration_path, "--design": design})
    endpoint = parse_endpoint(url)
    require_pymodbus()
    if not diameter_mm > 0:
        raise InputError(f"--diameter-mm must be > 0, got {diameter_mm!r}")
    if duration_s is not None and not duration_s > 0:
        raise InputError(f"--duration-s must be > 0, got {duration_s!r}")
    logging.basicConfig(level=logging.WARNING if quiet else logging.INFO,
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    log = logging.getLogger("sensgrip.cli.serve")
    imperfections = Imperfections()
    if disk_stiffness is not None:
        if not (math.isfinite(disk_stiffness) and disk_stiffness > 0):
            raise InputError(f"--disk-stiffness-n-per-m must be a positive number, got {disk_stiffness!r}")
        imperfections = dataclasses.replace(imperfections, disk_stiffness=disk_stiffness)
    backend = TwinBackend(design=design, imperfections=imperfections)
    if calibration_path is None:
        log.info("calibrating the stage on the twin (Experiment 1, seed %d)", seed)
        calibration = calibrate_log(run(Calibration(), backend, seed=seed))
    else:
        calibration = read_calibration(calibration_path)
    config = backend.config
    # the twin's history (for --log) costs 1.4 GB per hour at 1 kHz: kept only when asked for
    plant = StepTwin(config, diameter_mm * MM, seed=seed, initial_current=0.0, history=log_path is not None)
    if log_path is not None:
        log.info("keeping the run for --log: about 1.4 GB of memory per hour of serving")
    monitor = Monitor(grasp_monitor_config(calibration, GripperModel(config.design)))
    settings = EmulatorSettings(RobotiqScale(stroke=config.design.slider.stroke), watchdog=watchdog_s)
    emulator = RobotiqEmulator(plant, monitor, settings)
    recorder = None
    if mcap_path is not None:
        from sensgrip.online.live_log import LiveRecorder

        recorder = LiveRecorder(emulator, mcap_path)
    server = GripperServer(emulator, endpoint, speedup=speedup, device_id=device_id,
                           on_batch=None if recorder is None else recorder.flush,
                           max_request_rate=max_request_rate or None)

    def on_signal(signum: int) -> None:
        log.info("stopping on %s", signal.Signals(signum).name)
        server.stop_serving()

    async def main() -> None:
        aio = asyncio.get_running_loop()
        for signum in STOP_SIGNALS:
            try:
                aio.add_signal_handler(signum, on_signal, signum)
            except (RuntimeError, ValueError, NotImplementedError):  # not the main thread, or no such signal here
                pass
        task = asyncio.ensure_future(server.serve())
        try:
            await asyncio.wait_for(asyncio.shield(task), timeout=duration_s)
        except TimeoutError:
            server.stop_serving()
            await task

    # the event loop's handlers are removed when it closes (to the defaults, not to the CLI's
    # SIGTERM -> exception): put the previous ones back for the log's write
    previous = {signum: signal.getsignal(signum) for signum in STOP_SIGNALS}
    try:
        asyncio.run(main())
    except KeyboardInterrupt:  # a SIGINT before the event loop took the signals over
        log.info("interrupted")
    finally:
        for signum, handler in previous.items():
            if handler is not None:
                try:
                    signal.signal(signum, handler)
                except ValueError:  # not the main thread: nothing was changed
                    pass
        server.loop.stop()
        if recorder is not None:
            recorder.close()
            log.info("live log written to %s", mcap_path)
    if log_path is not None and plant.samples >= 2:
        write_log(plant.log(), log_path)
        log.info("run log written to %s (%d samples)", log_path, plant.samples)
