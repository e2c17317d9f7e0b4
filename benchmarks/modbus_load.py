"""Load on ``sensgrip serve``'s Modbus TCP server: requests per second with 10 concurrent clients.

    python benchmarks/modbus_load.py [--clients 10] [--seconds 10] [--speedup 1] [--quick]

The server (the twin, the monitor and the controller behind the Robotiq register map,
:mod:`sensgrip.online.modbus`) runs in this process, as ``sensgrip serve`` runs it; the gripper
is activated and holds the 92 mm disk at a force target while the load runs, so the control
loop is busy.  The clients run in a *separate process* (so they do not share this process's
interpreter lock): ``--clients`` pymodbus asyncio TCP clients, each sending one request after
the other as fast as the server answers, alternating a status read (function 4, 2000-2002) and
an extras read (function 3, 2100-2117).

Checked per client, on every answer:

* **lost**: a request without an answer (timeout, connection error) or with a Modbus exception;
* **reordered**: the extras' heartbeat (the sample counter, register 2115) going backwards between
  two answers of one client - the answers of one connection must come in the order asked;
* the server's own request count must equal the sum of the clients' answered requests.

Printed: requests/s sustained over the run (all clients), per-client rates, lost and reordered
counts (both must be 0), and the control loop's worst lag behind the wall clock and the samples
it dropped (it keeps real time if the lag stays below its 0.5 s limit and nothing is dropped).
Timings depend on the machine; on a shared one mark them as measured under load.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import multiprocessing as mp
import sys
import time


def client_process(host: str, port: int, clients: int, seconds: float, queue: mp.Queue) -> None:
    """Run ``clients`` asyncio clients for ``seconds``; put one dict of counts per client on ``queue``."""
    from pymodbus.client import AsyncModbusTcpClient

    async def one(k: int, t_end: float) -> dict:
        c = AsyncModbusTcpClient(host, port=port, timeout=2, retries=0)
        await c.connect()
        ok = lost = reordered = 0
        last_beat = -1
        wraps = 0
        i = 0
        while time.monotonic() < t_end:
            try:
                if i % 2:
                    res = await c.read_holding_registers(2100, count=18, device_id=9)
                else:
                    res = await c.read_input_registers(2000, count=3, device_id=9)
            except Exception:  # a timeout or a dropped connection: the answer is lost
                lost += 1
                i += 1
                continue
            i += 1
            if res.isError():
                lost += 1
                continue
            ok += 1
            if i % 2 == 0:  # an extras answer: its heartbeat must not go back
                beat = res.registers[15] + 65536 * wraps
                if last_beat >= 0 and beat < last_beat:
                    if last_beat - beat > 32768:  # the 16-bit counter wrapped
                        wraps += 1
                        beat += 65536
                    else:
                        reordered += 1
                last_beat = beat
        c.close()
        return {"client": k, "answered": ok, "lost": lost, "reordered": reordered}

    async def main() -> list[dict]:
        t_end = time.monotonic() + seconds
        return await asyncio.gather(*(one(k, t_end) for k in range(clients)))

    t0 = time.monotonic()
    results = asyncio.run(main())
    queue.put({"results": results, "wall_s": time.monotonic() - t0})


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--clients", type=int, default=10)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--speedup", type=float, default=1.0)
    parser.add_argument("--quick", action="store_true", help="3 s of load")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    seconds = 3.0 if args.quick else args.seconds

    from pymodbus.client import ModbusTcpClient

    from sensgrip.backends.twin import TwinBackend
    from sensgrip.estimation.calibration_file import calibrate_log
    from sensgrip.experiments import Calibration, run
    from sensgrip.mechanics import GripperModel
    from sensgrip.online import Monitor
    from sensgrip.online.controller import grasp_monitor_config
    from sensgrip.online.emulator import EmulatorSettings, RobotiqEmulator
    from sensgrip.online.modbus import GripperServer, parse_endpoint
    from sensgrip.online.robotiq import RobotiqScale
    from sensgrip.twin.stepper import StepTwin
    from sensgrip.units import MM

    backend = TwinBackend()
    calibration = calibrate_log(run(Calibration(), backend, seed=3))
    config = backend.config
    plant = StepTwin(config, 92.0 * MM, seed=3, initial_current=0.0)
    monitor = Monitor(grasp_monitor_config(calibration, GripperModel(config.design)))
    # the watchdog is off: the clients' reads keep it quiet anyway, and the gripping client sleeps
    emu = RobotiqEmulator(plant, monitor, EmulatorSettings(RobotiqScale(stroke=config.design.slider.stroke),
                                                           watchdog=0.0))
    server = GripperServer(emu, parse_endpoint("tcp://127.0.0.1:0"), speedup=args.speedup).start()
    host, port = server.address

    c = ModbusTcpClient(host, port=port)
    c.connect()
    c.write_registers(1000, [0, 0, 0], device_id=9)
    c.write_registers(1000, [0x0900, 0, 0], device_id=9)
    while (c.read_input_registers(2000, count=1, device_id=9).registers[0] >> 12) & 3 != 3:
        time.sleep(0.01)
    c.write_registers(1000, [0x0900, 255, 0xFF80], device_id=9)
    while c.read_input_registers(2000, count=1, device_id=9).registers[0] >> 14 == 0:
        time.sleep(0.01)
    gobj = c.read_input_registers(2000, count=1, device_id=9).registers[0] >> 14
    # the hold: the force reached its target and the contact forces were solved once (extras 2108)
    t_end = time.monotonic() + 60.0
    while c.read_holding_registers(2108, count=1, device_id=9).registers[0] == 0x8000 and time.monotonic() < t_end:
        time.sleep(0.05)

    requests0, samples0 = server.requests, server.loop.samples
    lag0, dropped0 = server.loop.worst_lag, server.loop.dropped
    server.loop.worst_lag = 0.0
    queue: mp.Queue = mp.get_context("spawn").Queue()
    proc = mp.get_context("spawn").Process(target=client_process, args=(host, port, args.clients, seconds, queue))
    t0 = time.monotonic()
    proc.start()
    out = queue.get(timeout=seconds + 60)
    proc.join()
    wall = time.monotonic() - t0
    served = server.requests - requests0
    samples = server.loop.samples - samples0
    results = out["results"]
    answered = sum(r["answered"] for r in results)
    lost = sum(r["lost"] for r in results)
    reordered = sum(r["reordered"] for r in results)
    mode = emu.mode
    c.write_registers(1000, [0, 0, 0], device_id=9)  # reset before leaving: the commander's exit is not a fault
    c.close()
    server.stop()
    report = {
        "clients": args.clients,
        "load_seconds": out["wall_s"],
        "requests_per_s": answered / out["wall_s"],
        "per_client_per_s": [r["answered"] / out["wall_s"] for r in results],
        "answered": answered,
        "server_counted": served,
        "lost": lost,
        "reordered": reordered,
        "gobj_during_load": gobj,
        "mode_after_load": mode,
        "loop_worst_lag_s": server.loop.worst_lag,
        "loop_dropped_samples": server.loop.dropped - dropped0,
        "loop_real_time_ratio": samples / (wall * config_rate(emu) * args.speedup),
        "lag_before_load_s": lag0,
    }
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(f"{args.clients} clients, {out['wall_s']:.1f} s: {report['requests_per_s']:.0f} requests/s sustained "
              f"({min(report['per_client_per_s']):.0f}..{max(report['per_client_per_s']):.0f} per client)")
        print(f"answered {answered}, counted by the server {served}, lost {lost}, reordered {reordered}")
        print(f"gripper: gOBJ = {gobj} before the load, mode {mode} after it")
        print(f"control loop: worst lag {report['loop_worst_lag_s'] * 1e3:.1f} ms, dropped "
              f"{report['loop_dropped_samples']} samples, {report['loop_real_time_ratio']:.3f} x real time "
              f"(worst lag {lag0 * 1e3:.1f} ms before the load, during activation and grasp)")
    ok = lost == 0 and reordered == 0 and served >= answered
    return 0 if ok else 1


def config_rate(emu) -> float:
    return emu.settings.rate_hz


if __name__ == "__main__":
    sys.exit(main())
