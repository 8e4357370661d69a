"""``avoidctl run``: the single 10 fps loop between the sensor, the pipeline and the arm.

Per frame: read the sensor -> the same step replay runs -> arm -> log -> view. The loop
alone reads the clock. However the run ends (duration, Ctrl-C, SIGTERM, a lost device,
an error), the arm halts and returns slowly to neutral, powered and held, and the log
and its sidecar are closed.
"""

from __future__ import annotations

import contextlib
import time
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from avoidctl.analysis.replay.summary import Summary
from avoidctl.config.pipeline import Pipeline
from avoidctl.config.sensors import fusion_of
from avoidctl.devices.arm import Arm, ArmFault, ArmLost, MyCobotArm, NoArm
from avoidctl.devices.ros2.audience import Ros2Audience
from avoidctl.devices.ros2.stop import END_REASON
from avoidctl.devices.sensor import Sensor, SensorLost
from avoidctl.errors import InputError, drop_stdout
from avoidctl.live.briefing import briefing
from avoidctl.live.keys import Keys
from avoidctl.live.liveview import Snapshot, View, make_view
from avoidctl.live.neutral import Sent, glide_to_neutral
from avoidctl.live.outlets import Outlets
from avoidctl.live.person import Memory, recall
from avoidctl.live.realtime import FrameGc, raise_priority
from avoidctl.live.record import LogFailed, RunRecord, default_stem, versions
from avoidctl.live.reload import ProfileWatcher
from avoidctl.live.sensor_watch import SilenceWatch
from avoidctl.live.setup import (
    RunOptions,
    Source,
    calibrated,
    first_contact,
    open_audience,
    open_foxglove,
    open_node,
    open_sensor,
    ports,
    say,
)
from avoidctl.live.stop_signals import Stop
from avoidctl.live.timing import Ticker, Timing
from avoidctl.records.frame_log import frame_columns
from avoidctl.step.animate import Pose, hold_neutral
from avoidctl.step.envelope import Commands
from avoidctl.step.stages import StepState

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_SENSOR_LOST = 3
EXIT_ARM_LOST = 4
EXIT_LOG_FAILED = 5
RELOAD_EVERY_FRAMES = 10


def run(pipeline: Pipeline, options: RunOptions) -> int:
    """Run until the duration ends, a signal arrives or a device is lost; the exit status.

    The log and its sidecar are created first, exclusively, so a second run given the
    same ``--log`` stops at once; everything else the user could have got wrong (ports)
    is checked before the arm is powered, and a run that ends before its first frame
    leaves no log behind."""
    memory = recall(options.person, pipeline)  # before anything is created
    fusion = fusion_of(pipeline.setup.loaded.profile.sensors)  # fixed for the run: its columns
    record = RunRecord.create(
        options.log,
        lambda: default_stem(pipeline.relationship.value, pipeline.dominance.value),
        frame_columns(None if fusion is None else fusion.count),
    )
    sims: list[Any] = []
    sensor: Source | None = None
    outlets = Outlets()
    arm: Arm = NoArm()
    stop = Stop()
    previous = stop.catch()
    view: View | None = None
    code = EXIT_OK
    reason = "duration"
    arm_ok = True
    sent: Sent | None = None
    summary = Summary()
    timing = Timing()
    ticker = Ticker()
    reloads: list[dict[str, Any]] = []
    try:
        sensor_port, sensor_serial, arm_port = ports(pipeline, options, sims)
        nobody_cm = pipeline.params.above_max_cm
        sensor = open_sensor(options, sensor_port, sensor_serial, fusion, nobody_cm)
        pipeline, calibration = calibrated(pipeline, options, sensor_port, sensor_serial)
        outlets.foxglove = open_foxglove(options, pipeline)
        listener = open_audience(options)
        outlets.node = open_node(options, pipeline, sensor, arm_port)
        if arm_port != "none":
            arm = MyCobotArm(
                arm_port,
                options.arm_baud,
                reply_timeout_s=options.arm_reply_timeout_s,
                max_servo_temp_c=pipeline.setup.loaded.profile.robot.max_servo_temp_c,
                measure=options.ros2,  # for /joint_states
            )
        arm.open()
        first_contact(sensor, pipeline.setup.loaded.profile.sensor.lost_after_s)
        realtime: str | None = None  # not asked for
        if options.realtime:
            realtime, note = raise_priority()
            if note is not None:
                say(note)
        lines = briefing(pipeline, calibration, arm=arm_port != "none")
        lines += [] if memory is None else [memory.describe()]
        print("\n".join(lines), flush=True)
        record.write_sidecar(
            log=str(record.log),
            command_line=options.command_line,
            started_at=datetime.now(UTC).isoformat(),
            versions=versions(),
            ports={"sensor": sensor_port, "sensor_serial_number": sensor_serial, "arm": arm_port},
            simulated=options.sim,
            **pipeline.setup.as_record(),  # the profile resolved, and its files as read
            overrides=options.overrides,
            calibration=calibration,
            relationship=pipeline.relationship.value,
            dominance=pipeline.dominance.value,
            briefing=lines,
            realtime=realtime,
            audience=options.audience,
            person=None if memory is None else memory.as_record(),
            **options.sidecar,
        )
        now = arm.connect()
        sent = Sent(Pose(sent=now), pipeline.animator)
        if now is not None and (outside := pipeline.animator.envelope.outside(now)):
            notice = (
                f"the arm is outside the profile's limits: {', '.join(outside)}; bringing it "
                f"inside at {pipeline.animator.envelope.max_step:g} deg a frame"
            )
            print(f"avoidctl: {notice}", flush=True)
            record.write_sidecar(start_pose_deg=list(now), start_outside_limits=outside)
        glide_to_neutral(sent, arm)
        for sim in sims:
            sim.rewind()
        view = make_view(options.live)
        code, reason = _loop(
            pipeline,
            options,
            sensor,
            arm,
            record,
            view,
            summary,
            timing,
            ticker,
            stop,
            reloads,
            sent,
            outlets,
            memory,
            listener,
        )
    except ArmFault as exc:  # it answers: halted and back to neutral, if it has moved at all
        code, reason = EXIT_ARM_LOST, f"arm fault: {exc}"
        say(
            f"the arm cannot be driven: {exc}"
            if sent is None
            else f"the arm reports a fault: {exc}; halting and returning to neutral"
        )
    except ArmLost as exc:
        arm_ok = False
        code, reason = EXIT_ARM_LOST, f"arm lost: {exc}"
    except SensorLost as exc:  # silent from the start: nothing has moved
        code, reason = EXIT_SENSOR_LOST, f"sensor lost: {exc}"
        say(str(exc))
    except LogFailed as exc:
        code, reason = EXIT_LOG_FAILED, str(exc)
    except BaseException as exc:  # the output closed, or a bug: the arm still goes to
        code, reason = EXIT_FAILED, f"stopped by {type(exc).__name__}: {exc}"  # neutral
        raise
    finally:
        # the arm first: nothing that fails here (a terminal gone with SIGHUP, a full
        # disk) may keep it from halting and going back to neutral
        if not arm_ok:
            say(f"the arm is lost: {reason.removeprefix('arm lost: ')}")
        if arm_ok and sent is not None:
            try:
                arm.halt()
                glide_to_neutral(sent, arm)
            except ArmLost as exc:
                code, reason = EXIT_ARM_LOST, f"arm lost while returning to neutral: {exc}"
                say(reason)
        # a stop signal on the way back to neutral is a stop all the same: whoever sent it
        # (a study's experimenter) must not see the run end as if nothing had happened
        if code == EXIT_OK and stop.code is not None:
            code, reason = stop.code, stop.reason
        if view is not None:
            with contextlib.suppress(OSError):
                view.close()
        if code == EXIT_LOG_FAILED:
            say(f"{reason}; the arm is at neutral, {record.rows} frames are in the log")
        if record.data:
            try:
                end = {
                    "ended_at": datetime.now(UTC).isoformat(),
                    "end_reason": reason,
                    "exit_status": code,
                    "frames": record.rows,
                    "avoidances": len(summary.avoidances),
                    "timing": {**timing.summary(), "skipped_deadlines": ticker.skipped},
                    "first_frame_unix_s": ticker.t0 + time.time() - time.monotonic(),
                    "sensor": sensor.reader.stats.as_json() if sensor is not None else None,
                    "end_strain": summary.end_strain,
                }
                record.write_end(end, reloads=reloads)
            except LogFailed as exc:
                say(str(exc))

        record.close()
        outlets.close()
        if sensor is not None:
            sensor.close()
        arm.close()
        for sim in sims:
            sim.stop()
        Stop.restore(previous)
        if memory is not None and record.rows:
            try:
                memory.keep(summary.end_strain)
            except OSError as exc:
                say(f"could not keep {memory.person_id}'s strain for the next run: {exc}")
        if memory is not None:
            memory.release()
    if record.rows:
        try:
            _print_end(summary, timing, reason, record.log)
        except OSError:  # nobody reads it any more (a closed pipe or terminal); the
            drop_stdout()  # sidecar has it all
    return code


def _loop(
    pipeline: Pipeline,
    options: RunOptions,
    sensor: Source,
    arm: Arm,
    record: RunRecord,
    view: View,
    summary: Summary,
    timing: Timing,
    ticker: Ticker,
    stop: Stop,
    reloads: list[dict[str, Any]],
    sent: Sent,
    outlets: Outlets,
    memory: Memory | None,
    listener: Ros2Audience | None,
) -> tuple[int, str]:
    """The frames, until a stop; the exit status and why."""
    watcher = ProfileWatcher(pipeline, options.overrides)
    state = pipeline.start(0.0 if memory is None else memory.start_strain)
    lost_since: float | None = None
    silence = SilenceWatch(pipeline.setup.loaded.profile.sensor)
    pending: Pipeline | None = None  # a reload waiting for the avoidance to end
    status = ""
    collector = FrameGc()
    collector.start()
    keys = Keys(options.audience)  # the experimenter's: marks, notes, audience, end
    ticker.start()
    try:
        keys.open(view)
        while True:
            deadline, start = ticker.wait()
            cpu = time.process_time()
            time_s = start - ticker.t0
            if outlets.stop_asked():
                return EXIT_OK, END_REASON
            if stop.code is not None:
                return stop.code, stop.reason
            if options.duration_s is not None and time_s >= options.duration_s:
                return EXIT_OK, "duration"
            if options.ends and (why := options.ends(time_s, summary, keys.end_pressed)):
                return EXIT_OK, why
            raw: float | None = None
            if lost_since is None:
                try:
                    raw = sensor.read()
                except SensorLost as exc:
                    lost_since = start
                    view.message(
                        f"sensor lost ({exc}); arm to neutral; reopening {sensor.port} ..."
                    )
            elif sensor.try_reopen():
                lost_since = None
                view.message(f"sensor back on {sensor.port}")
            elif start - lost_since > options.sensor_reconnect_s:
                say(
                    f"the sensor on {sensor.port} is gone and did not come back "
                    f"within {options.sensor_reconnect_s:g} s"
                )
                return EXIT_SENSOR_LOST, "sensor lost"
            read_at = time.monotonic()
            if listener is not None:  # the newest word wins: a tracker's count, or a key
                options.audience = keys.audience = listener.latest(options.audience)
            sent_pose = state.pose
            state, frames, commands = pipeline.advance(state, [raw], [options.audience])
            frame, command = frames.frame(0), commands.command(0)
            if lost_since is not None:  # from what was really sent, not the step's new target
                pose, command = hold_neutral(pipeline.animator, sent_pose)
                state = StepState(state.dislike, pose)
                commands = Commands.of([command])
            arm.send(command)
            sent.pose = state.pose
            arm.check()
            sent_at = time.monotonic()
            times = np.array([time_s])
            each = sensor.take_each() if isinstance(sensor, Sensor) else None  # per-sensor raw
            record.write_frames(times, frames, commands, each)
            outlets.publish(start, frame, command, each, arm, pipeline.params, keys)
            summary.add(times, frames)
            change = silence.frame(time_s, frame.frame, sensor.reader.stats, sensor.silence)
            if change is not None:
                record.write_sidecar(sensor_events=silence.events)
                if change == "lost":
                    say(silence.said(change, sensor.port))
                    return EXIT_SENSOR_LOST, silence.lost_reason()
                view.message(silence.said(change, sensor.port))
            if keys.poll(frame.frame, time_s, view):
                record.write_sidecar(**keys.record())
            options.audience = keys.audience
            outlets.after_frame(time_s, summary, keys, silence, timing, ticker, lost_since)
            if frame.frame % RELOAD_EVERY_FRAMES == 0:
                watcher.poll()
            outcome = watcher.take()
            # an avoidance plays on into the next frame (even if another fires next, this
            # one is over): a reload waits, so that it plays out under its own envelope
            avoiding_on = state.dislike.avoid_until > frame.frame + 1
            if isinstance(outcome, InputError):
                status = "profile edit rejected; running on the previous version"
                view.message(f"{status}: {outcome}")
            elif outcome is not None:
                pending = outcome  # a newer edit replaces one still waiting
                if avoiding_on:
                    status = "profile edit read; it takes effect when this avoidance ends"
                    view.message(status)
            if pending is not None and not avoiding_on:
                pipeline, pending = pending, None
                sent.animator = pipeline.animator
                status = f"profile reloaded from {watcher.path} at frame {frame.frame}"
                view.message(status)
                for line in briefing(pipeline, about_sensor=False)[1:-1]:
                    view.message(f"  now: {line}")
                reloads.append(
                    {"frame": frame.frame, "time_s": time_s, **pipeline.setup.as_record()}
                )
                record.write_sidecar(reloads=reloads)  # on disk now, should the run be killed
            view.show(
                Snapshot(
                    time_s,
                    frame,
                    command,
                    pipeline.params,
                    timing.achieved_hz(),
                    timing.worst_ms(),
                    timing.overruns,
                    sensor.reader.stats,
                    status,
                    record.data.get("calibration"),
                    options.audience,
                    keys.typing(),
                    silence.panel(time_s),
                )
            )
            timing.add(
                deadline, start, time.monotonic(), sent_at - read_at, time.process_time() - cpu
            )
            arm.poll_health()  # between frames; writes its queries, never waits
            collector.between_frames(ticker.slack_s())
    finally:
        keys.close()
        collector.stop()
        watcher.close()  # a reload still being read has no run to go to


def _print_end(summary: Summary, timing: Timing, reason: str, log: Path) -> None:
    t = timing.summary()
    print(
        f"run ended ({reason}): {summary.frames} frames, {len(summary.avoidances)} "
        f"avoidance{'' if len(summary.avoidances) == 1 else 's'}; "
        f"{t['achieved_hz']:.2f} Hz, period error p99 {t['period_error_p99_ms']:.2f} ms, "
        f"overruns {t['overruns']}, worst frame {t['worst_frame_ms']:.1f} ms; log {log}",
        flush=True,
    )
