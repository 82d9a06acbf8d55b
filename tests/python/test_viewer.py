"""What a person sees: `ipm view` and the recordings in the Rerun viewer.

- the recordings hold every entity of the layout with the rows expected, and the walking robot's
  joints sit where the engine's forward kinematics of its joint outputs puts them;
- `ipm view` says what to install when the viewer is missing or at another version, binds its
  servers to loopback only, and ends the viewer it started;
- screenshots of the native viewer (Xvfb + software Vulkan) and of the web viewer (Debian's
  chromium with software WebGL, driven by chromium-driver until the canvas has drawn) show the
  robot's and the points' colours in the 3D view.

The screenshot tests skip with the reason only where no display or browser can start
(`tests/run.sh` installs xvfb, mesa-vulkan-drivers, chromium and chromium-driver).
"""

import math
import os
import pathlib
import shutil
import signal
import subprocess
import sys
import time

import pytest

import telemetry_helpers as th

VENV_RERUN = pathlib.Path(sys.prefix) / "bin" / "rerun"

# Colours of src/telemetry/scene.rs (the robot's links and joints, its torso, ZMP, capture point).
BODY_RGB = (110, 130, 150)
TORSO_RGB = (40, 160, 150)
ZMP_RGB = (230, 120, 20)
CP_RGB = (30, 120, 230)

pytestmark = pytest.mark.skipif(th.telemetry_skip_reason() is not None, reason=str(th.telemetry_skip_reason()))


def rerun_exe():
    """The viewer of the venv's rerun-sdk (the pinned 0.36.3)."""
    exe = shutil.which("rerun", path=str(VENV_RERUN.parent)) or shutil.which("rerun")
    assert exe, "rerun-sdk's `rerun` is not installed (tests/requirements.txt)"
    return exe


@pytest.fixture(scope="module")
def main_job(tmp_path_factory):
    """`ipm all` once: its walking push recovery and study recordings."""
    out = tmp_path_factory.mktemp("all")
    th.run_ipm(["all", "--quiet", "--out", out])
    return out


def chunks(path):
    from rerun.experimental import RrdReader

    return list(RrdReader(str(path)).stream().to_chunks())


def rows_per_entity(path):
    """{entity: temporal rows}, and the entities with static rows."""
    counts, static = {}, set()
    for c in chunks(path):
        if c.is_static:
            static.add(c.entity_path)
        else:
            counts[c.entity_path] = counts.get(c.entity_path, 0) + c.num_rows
    return counts, static


def test_the_walking_recording_holds_every_part_of_the_robot_scene_every_10_ms(main_job):
    rrd = main_job / "walking" / "push_recovery.rrd"
    counts, _ = rows_per_entity(rrd)
    base = "/world/walking/engine"
    # 8 s at one pose per 10 ms.
    poses = 800
    for part in ("footprints", "planned", "swing_path", "feet", "support", "body/links", "body/joints",
                 "body/torso", "points", "push"):
        assert counts.get(f"{base}/{part}") == poses, (part, counts.get(f"{base}/{part}"))
    assert counts.get("/events/walking/engine", 0) >= 4, "push start/end and footsteps"
    plots = [e for e in counts if e.startswith("/plots/walking/engine/")]
    assert {"/plots/walking/engine/com", "/plots/walking/engine/joint", "/plots/walking/engine/zmp"} <= set(plots)
    for p in plots:
        assert counts[p] == 8000, (p, counts[p])


def test_the_robots_joints_are_the_engines_kinematics_of_its_joint_outputs(main_job):
    """Knee and hip of each leg in the recording against the forward kinematics of the recorded
    joint angles (hip roll, hip pitch, knee) from the recorded ankle, written out here."""
    import pyarrow as pa  # noqa: F401  (rerun-sdk's dependency; the record batches are arrow)

    mcap = main_job / "walking" / "push_recovery.mcap"
    samples = th.mcap_samples(mcap)[("walking", "engine")]
    by_time = {round(s["time"], 9): s for s in samples}
    thigh, shin = 0.28, 0.28
    checked = 0
    for c in chunks(main_job / "walking" / "push_recovery.rrd"):
        if c.entity_path != "/world/walking/engine/body/joints":
            continue
        batch = c.to_record_batch()
        cols = {f.name: batch.column(f.name).to_pylist() for f in batch.schema}
        times = cols["sim_time"]
        positions = cols["Points3D:positions"]
        for t, joints in zip(times, positions):
            s = by_time[round(t.total_seconds() if hasattr(t, "total_seconds") else t / 1e9, 9)]
            for k, leg in enumerate(("left", "right")):
                hip, knee, ankle = joints[3 * k: 3 * k + 3]
                roll, pitch, flex = (s[f"joint.{leg}.{j}"] for j in ("hip_roll", "hip_pitch", "knee"))
                # Engine FK (src/engine/ik.rs): thigh angle pitch, shin angle pitch - knee.
                r = thigh * math.cos(pitch) + shin * math.cos(pitch - flex)
                d = (thigh * math.sin(pitch) + shin * math.sin(pitch - flex), r * math.sin(roll), -r * math.cos(roll))
                foot = (s[f"foot.{leg}.x"], s[f"foot.{leg}.y"], s[f"foot.{leg}.z"])
                assert ankle == pytest.approx(foot, abs=1e-6)
                assert hip == pytest.approx([foot[i] - d[i] for i in range(3)], abs=1e-6)
                rt = thigh * math.cos(pitch)
                thigh_v = (thigh * math.sin(pitch), rt * math.sin(roll), -rt * math.cos(roll))
                assert knee == pytest.approx([hip[i] + thigh_v[i] for i in range(3)], abs=1e-6)
                checked += 1
    assert checked >= 2 * 800


def test_every_placed_footstep_is_where_the_plan_said_and_the_plan_is_drawn(main_job):
    """The engine's planned footholds (`plan.next`, `plan.second`, `plan.third`) against where its feet land: each landing is
    on the foothold `plan.next` named just before it (the plan is re-aimed by a recovery step, never
    after touch-down), and the recording's planned outlines are centred on them (those not
    under a foot)."""
    samples = th.mcap_samples(main_job / "walking" / "push_recovery.mcap")[("walking", "engine")]
    landings = 0
    for before, after in zip(samples, samples[1:]):
        if before["swing.z"] > 1e-9 and after["swing.z"] <= 1e-9:
            # Touch-down; `swing.*` holds the foot that swung last: the one that just landed.
            landed = (after["swing.x"], after["swing.y"])
            assert landed == pytest.approx((before["plan.next.x"], before["plan.next.y"]), abs=1e-6), before["time"]
            landings += 1
    assert landings >= 10, landings
    # Three footholds ahead while walking (from the first step to before the push), each a step
    # apart.
    walking = [s for s in samples if 1.0 <= s["time"] < 2.5]
    assert walking
    for s in walking[::50]:
        ahead = [(s[f"plan.{k}.x"], s[f"plan.{k}.y"]) for k in ("next", "second", "third")]
        for a, b in zip(ahead, ahead[1:]):
            assert 0.05 < math.dist(a, b) < 0.4, (s["time"], ahead)
    drawn = 0
    by_time = {round(s["time"], 9): s for s in samples}
    for c in chunks(main_job / "walking" / "push_recovery.rrd"):
        if c.entity_path != "/world/walking/engine/planned":
            continue
        batch = c.to_record_batch()
        cols = {f.name: batch.column(f.name).to_pylist() for f in batch.schema}
        for t, strips in zip(cols["sim_time"], cols["LineStrips3D:strips"]):
            s = by_time[round(t.total_seconds() if hasattr(t, "total_seconds") else t / 1e9, 9)]
            plan = [(s[f"plan.{k}.x"], s[f"plan.{k}.y"]) for k in ("next", "second", "third")]
            for strip in strips or []:
                centre = (sum(p[0] for p in strip[:4]) / 4, sum(p[1] for p in strip[:4]) / 4)
                # The sole's centre sits ahead of the ankle by half of toe + heel.
                assert any(abs(centre[1] - y) < 1e-6 and abs(centre[0] - x) < 0.1 for x, y in plan), (t, centre)
                drawn += 1
    assert drawn > 800, drawn


def test_an_mcap_recording_views_as_its_rrd_does(main_job, tmp_path):
    """`ipm view FILE.mcap --save OUT.rrd`: the MCAP file read back into a Rerun recording holds
    the same entities with the same rows as the .rrd recorded beside it."""
    out = tmp_path / "from_mcap.rrd"
    env = dict(os.environ, IPM_RERUN=rerun_exe())
    r = run_view([main_job / "walking" / "push_recovery.mcap", "--save", out], env=env, timeout=120)
    assert r.returncode == 0, r.stderr
    direct, direct_static = rows_per_entity(main_job / "walking" / "push_recovery.rrd")
    viewed, viewed_static = rows_per_entity(out)
    # `ipm view` also loads the robot.urdf beside the file (its own test below).
    urdf = {e for e in viewed_static if e.startswith(("/ipm_walker", "/tf_static"))}
    assert urdf, "the URDF beside the recording is loaded"
    assert viewed == direct
    assert viewed_static - urdf == direct_static
    bad = tmp_path / "bad.mcap"
    bad.write_text("not a recording")
    r = run_view([bad, "--save", tmp_path / "bad.rrd"])
    assert r.returncode != 0 and "not an MCAP file" in r.stderr, r.stderr
    assert not (tmp_path / "bad.rrd").exists(), "a refused input leaves no output"


def test_an_mcap_file_that_is_not_ours_goes_to_reruns_own_loader(tmp_path):
    """A foreign MCAP (a JSON channel of another tool) holds no ipm recording: `--save` says so and
    writes nothing; opening it hands the file to Rerun's own MCAP loader."""
    from mcap.writer import Writer

    foreign = tmp_path / "other.mcap"
    with open(foreign, "wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema(name="Other", encoding="jsonschema", data=b"{}")
        cid = w.register_channel(topic="/other", message_encoding="json", schema_id=sid)
        for i in range(3):
            w.add_message(channel_id=cid, log_time=i, publish_time=i, data=b'{"a": 1}')
        w.finish()
    r = run_view([foreign, "--save", tmp_path / "out.rrd"], env=dict(os.environ, IPM_RERUN=rerun_exe()))
    assert r.returncode != 0 and "holds no ipm recording (3 messages of other channels)" in r.stderr, r.stderr
    assert not (tmp_path / "out.rrd").exists()


def axis_angle_matrix(axis, angle):
    x, y, z = axis
    c, s = math.cos(angle), math.sin(angle)
    t = 1 - c
    return [[c + x * x * t, x * y * t - z * s, x * z * t + y * s],
            [y * x * t + z * s, c + y * y * t, y * z * t - x * s],
            [z * x * t - y * s, z * y * t + x * s, c + z * z * t]]


def test_view_loads_the_urdf_with_rerun_and_the_recorded_frames_pose_it_as_the_engine(main_job, tmp_path):
    """`ipm view push_recovery.rrd` loads robot.urdf beside it with Rerun's own URDF loader into
    the same recording: the URDF's links are drawn (`/ipm_walker/visual_geometries`), and the
    recording's link frames (pelvis, then each joint's Transform3D from its parent link) chained
    from the pelvis put each foot link where the engine's foot outputs are."""
    out = tmp_path / "with_robot.rrd"
    r = run_view([main_job / "walking" / "push_recovery.rrd", "--save", out], env=dict(os.environ, IPM_RERUN=rerun_exe()),
                 timeout=120)
    assert r.returncode == 0, r.stderr
    _, static = rows_per_entity(out)
    links = {e.split("/")[3] for e in static if e.startswith("/ipm_walker/visual_geometries/")}
    assert {"pelvis", "torso", "left_thigh", "right_shin", "left_foot", "right_foot"} <= links, links
    frames = {}  # child frame -> {time: (parent, translation, axis, angle)}
    for c in chunks(out):
        if not c.entity_path.startswith("/world/walking/engine/frames/") or c.is_static:
            continue
        batch = c.to_record_batch()
        cols = {f.name: batch.column(f.name).to_pylist() for f in batch.schema}
        rows = zip(cols["sim_time"], cols["Transform3D:translation"], cols["Transform3D:rotation_axis_angle"],
                   cols["Transform3D:parent_frame"], cols["Transform3D:child_frame"])
        for t, tr, rot, parent, child in rows:
            t = round(t.total_seconds() if hasattr(t, "total_seconds") else t / 1e9, 9)
            rot = rot[0]
            angle = rot["angle"] if not isinstance(rot["angle"], dict) else next(iter(rot["angle"].values()))
            frames.setdefault(child[0], {})[t] = (parent[0], tr[0], rot["axis"], angle)
    assert len(frames["pelvis"]) == 800 and "walking/engine/follow" in frames, sorted(frames)
    samples = {round(s["time"], 9): s for s in th.mcap_samples(main_job / "walking" / "push_recovery.mcap")[("walking", "engine")]}
    checked = 0
    for t in sorted(frames["pelvis"])[::20]:
        s = samples[t]
        for leg in ("left", "right"):
            link, chain = f"{leg}_foot", []
            while link != "pelvis":
                parent, tr, axis, angle = frames[link][t]
                chain.append((tr, axis, angle))
                link = parent
            rot = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
            at = list(frames["pelvis"][t][1])
            for tr, axis, angle in reversed(chain):
                at = [at[i] + sum(rot[i][k] * tr[k] for k in range(3)) for i in range(3)]
                m = axis_angle_matrix(axis, angle)
                rot = [[sum(rot[i][k] * m[k][j] for k in range(3)) for j in range(3)] for i in range(3)]
            foot = [s[f"foot.{leg}.{a}"] for a in "xyz"]
            assert at == pytest.approx(foot, abs=1e-5), (t, leg)
            checked += 1
        follow = frames["walking/engine/follow"][t][1]
        assert follow[:2] == pytest.approx([s["com.x"], s["com.y"]], abs=1e-6) and follow[2] == 0
    assert checked >= 80


def quat_matrix(q):
    x, y, z, w = q
    return [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]


def test_foxglove_frame_transforms_pose_the_urdf_as_the_engine(main_job):
    """The MCAP's `ipm/walking/engine/tf` (foxglove.FrameTransforms, what Foxglove's 3D panel
    poses robot.urdf by): from the scene's `world` frame to the pelvis and down each leg's link
    frames, the foot links sit where the engine's foot outputs are."""
    mcap = main_job / "walking" / "push_recovery.mcap"
    tfs = [m for topic, m, _, _ in th.mcap_messages(mcap) if topic == "ipm/walking/engine/tf"]
    assert len(tfs) == 800, len(tfs)
    samples = {round(s["time"], 9): s for s in th.mcap_samples(mcap)[("walking", "engine")]}
    for m in tfs[::40]:
        s = samples[round(m["time"], 9)]
        by_child = {child: (parent, xyz, q) for parent, child, xyz, q in m["transforms"]}
        assert by_child["pelvis"][0] == "world"
        for leg in ("left", "right"):
            chain, link = [], f"{leg}_foot"
            while link != "world":
                parent, xyz, q = by_child[link]
                chain.append((xyz, q))
                link = parent
            rot, at = [[1, 0, 0], [0, 1, 0], [0, 0, 1]], [0.0, 0.0, 0.0]
            for xyz, q in reversed(chain):
                at = [at[i] + sum(rot[i][k] * xyz[k] for k in range(3)) for i in range(3)]
                m3 = quat_matrix(q)
                rot = [[sum(rot[i][k] * m3[k][j] for k in range(3)) for j in range(3)] for i in range(3)]
            assert at == pytest.approx([s[f"foot.{leg}.{a}"] for a in "xyz"], abs=1e-9), (m["time"], leg)


def test_every_study_unit_shows_its_model_in_3d(main_job):
    counts, static = rows_per_entity(main_job / "study" / "edges.rrd")
    units = {e.split("/")[3] for e in counts if e.startswith("/world/study/")}
    assert len(units) == 28, units  # the 14 (model, strategy set) pairs, recovered and fallen
    for u in units:
        for part in ("body/links", "body/masses", "points"):
            assert counts.get(f"/world/study/{u}/{part}", 0) > 0, (u, part)
        for part in ("foot", "band"):
            assert f"/world/study/{u}/{part}" in static, (u, part)
    flywheels = {u for u in units if f"/world/study/{u}/body/flywheel" in counts}
    assert flywheels == {u for u in units if u.startswith(("lippfm", "elippfm"))}


def run_view(args, env=None, timeout=30):
    return subprocess.run([str(th.ipm_binary()), "view", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, env=env)


def test_view_says_what_to_install_when_the_viewer_is_missing_or_another_version(tmp_path, main_job):
    rrd = main_job / "walking" / "push_recovery.rrd"
    env = dict(os.environ, IPM_RERUN=str(tmp_path / "no-such-rerun"))
    r = run_view([rrd], env=env)
    assert r.returncode == 2
    assert "pip install rerun-sdk==0.36.3" in r.stderr and "no-such-rerun" in r.stderr, r.stderr
    old = tmp_path / "rerun"
    old.write_text("#!/bin/sh\necho 'rerun-cli 0.35.0 (base) [rustc 1.90]'\n")
    old.chmod(0o755)
    r = run_view([rrd], env=dict(os.environ, IPM_RERUN=str(old)))
    assert r.returncode == 2 and "is Rerun 0.35.0" in r.stderr and "rerun-sdk==0.36.3" in r.stderr, r.stderr
    r = run_view([tmp_path / "missing.rrd"], env=dict(os.environ, IPM_RERUN=rerun_exe()))
    assert r.returncode == 2 and "missing.rrd" in r.stderr, r.stderr


def listening(pid_tree):
    """{(address, port)} of TCP sockets in LISTEN held by the processes `pid_tree`."""
    inodes = set()
    for pid in pid_tree:
        try:
            for fd in os.listdir(f"/proc/{pid}/fd"):
                try:
                    link = os.readlink(f"/proc/{pid}/fd/{fd}")
                except OSError:
                    continue
                if link.startswith("socket:["):
                    inodes.add(link[8:-1])
        except OSError:
            continue
    found = set()
    for table, v6 in (("/proc/net/tcp", False), ("/proc/net/tcp6", True)):
        try:
            lines = open(table).read().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            f = line.split()
            if f[3] != "0A" or f[9] not in inodes:  # 0A: LISTEN
                continue
            addr, port = f[1].split(":")
            if v6:
                ip = "::1" if addr == "00000000000000000000000001000000" else ("::" if set(addr) == {"0"} else addr)
            else:
                ip = ".".join(str(int(addr[i: i + 2], 16)) for i in (6, 4, 2, 0))
            found.add((ip, int(port, 16)))
    return found


def descendants(pid):
    out, todo = [pid], [pid]
    while todo:
        p = todo.pop()
        try:
            kids = open(f"/proc/{p}/task/{p}/children").read().split()
        except OSError:
            kids = []
        out += map(int, kids)
        todo += map(int, kids)
    return out


def start_web_view(target_args, tmp_path):
    port, web_port = th.free_port(), th.free_port()
    env = dict(os.environ, IPM_RERUN=rerun_exe())
    proc = subprocess.Popen([str(th.ipm_binary()), "view", "--web", *map(str, target_args), "--port", str(port),
                             "--web-port", str(web_port)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env, cwd=tmp_path)
    th.wait_for_port(port, timeout=60)
    th.wait_for_port(web_port, timeout=60)
    return proc, port, web_port


def stop_view(proc):
    """SIGTERM to the ipm process we started; it must end the viewer it started too."""
    tree = descendants(proc.pid)
    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=20)
    deadline = time.time() + 20
    while time.time() < deadline and any(os.path.exists(f"/proc/{p}") and not is_zombie(p) for p in tree[1:]):
        time.sleep(0.2)
    assert not [p for p in tree[1:] if os.path.exists(f"/proc/{p}") and not is_zombie(p)], "the viewer outlived ipm view"


def is_zombie(pid):
    try:
        return open(f"/proc/{pid}/stat").read().split()[2] == "Z"
    except OSError:
        return True


def test_view_web_listens_on_loopback_only_and_ends_its_viewer(main_job, tmp_path):
    proc, port, web_port = start_web_view([main_job / "walking" / "push_recovery.rrd"], tmp_path)
    try:
        socks = listening(descendants(proc.pid))
        assert ("127.0.0.1", port) in socks and ("127.0.0.1", web_port) in socks, socks
        beyond = {s for s in socks if s[0] not in ("127.0.0.1", "::1")}
        assert not beyond, f"listening beyond loopback: {beyond}"
    finally:
        stop_view(proc)
    out = proc.stdout.read()
    assert f"http://127.0.0.1:{web_port}/?url=rerun%2Bhttp://127.0.0.1:{port}/proxy" in out, out


def colour_pixels(png, rgb, tol=60):
    """Pixels within `tol` of `rgb` per channel (the 3D view shades its colours)."""
    from PIL import Image

    img = Image.open(png).convert("RGB")
    w, h = img.size
    px = img.load()
    n = 0
    for y in range(0, h, 2):
        for x in range(0, w // 2, 2):  # the 3D view is the left part of the tab
            p = px[x, y]
            if all(abs(p[i] - rgb[i]) <= tol for i in range(3)):
                n += 1
    return n


def assert_scene_drawn(png):
    from PIL import Image

    img = Image.open(png).convert("RGB")
    assert len(set(img.resize((64, 36)).getdata())) > 50, "the screenshot is blank"
    for name, rgb in (("robot", BODY_RGB), ("torso", TORSO_RGB)):
        assert colour_pixels(png, rgb) > 20, f"no {name} pixels {rgb} in {png}"
    points = colour_pixels(png, ZMP_RGB) + colour_pixels(png, CP_RGB)
    assert points > 20, f"no ZMP or capture point pixels in {png}"


def test_native_viewer_screenshot_shows_the_walking_robot(main_job, tmp_path):
    if not shutil.which("xvfb-run"):
        pytest.skip("no xvfb-run: install xvfb (tests/run.sh does)")
    shot = tmp_path / "native.png"
    cmd = ["xvfb-run", "-a", "-s", "-screen 0 1600x900x24", rerun_exe(), "--renderer", "vulkan", "--window-size",
           "1280x720", "--screenshot-to", str(shot), str(main_job / "walking" / "push_recovery.rrd")]
    # The viewer exits 102 after writing the PNG (stack notes): the file is what counts.
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120, cwd=tmp_path)
    if not shot.exists() and ("cannot open display" in r.stderr or "Vulkan" in r.stderr and "adapter" in r.stderr):
        pytest.skip(f"no display or software Vulkan here: {r.stderr[-300:]}")
    assert shot.exists(), r.stderr[-2000:]
    assert_scene_drawn(shot)


def test_web_viewer_screenshot_in_chromium_shows_the_walking_robot(main_job, tmp_path):
    chromium, driver = shutil.which("chromium"), shutil.which("chromedriver")
    if not (chromium and driver):
        pytest.skip("no chromium/chromium-driver: install them (tests/run.sh does)")
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    proc, port, web_port = start_web_view([main_job / "walking" / "push_recovery.rrd"], tmp_path)
    shot = tmp_path / "web.png"
    try:
        opts = webdriver.ChromeOptions()
        opts.binary_location = chromium
        for a in ("--headless=new", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                  "--window-size=1280,720", f"--user-data-dir={tmp_path / 'profile'}"):
            opts.add_argument(a)
        browser = webdriver.Chrome(service=Service(driver), options=opts)
        try:
            browser.get(f"http://127.0.0.1:{web_port}/?url=rerun%2Bhttp://127.0.0.1:{port}/proxy")
            # The 41 MB viewer wasm compiles first: wait until the canvas shows the robot.
            deadline = time.time() + 180
            while True:
                time.sleep(3)
                browser.save_screenshot(str(shot))
                try:
                    assert_scene_drawn(shot)
                    break
                except AssertionError:
                    if time.time() > deadline:
                        raise
        finally:
            browser.quit()
    finally:
        stop_view(proc)


def test_view_live_shows_every_sample_a_study_publishes(tmp_path):
    zport = th.free_port()
    endpoint = f"tcp/127.0.0.1:{zport}"
    proc, _, _ = start_web_view(["--live", "ipm/live/**", "--listen", endpoint], tmp_path)
    try:
        th.wait_for_port(zport, timeout=60)
        pub = th.run_ipm(["study", "--quiet", "--models", "lipm", "--out", tmp_path / "study", "--publish",
                          "--run", "live", "--connect", endpoint])
        sent = int(pub.stdout.split("published run live: ")[1].split(" samples")[0])
        assert sent > 0
        time.sleep(2)
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=30)
    out = proc.stdout.read()
    assert proc.returncode == 0, proc.stderr.read()[-2000:]
    assert f"view: {sent} samples, 2 events shown" in out, out


def test_the_cosim_is_recorded_live_with_every_output_and_the_robot(main_job):
    """The master records as it steps: one unit per FMU instance, every output of each (the
    engine's joints too, which the CSV does not hold), equal to the CSV where both have them."""
    import csv

    with open(main_job / "cosim" / "walking_lippfm.csv") as f:
        rows = list(csv.DictReader(f))
    recorded = th.mcap_samples(main_job / "cosim" / "walking_lippfm.mcap")
    assert {u for _, u in recorded} == {"engine", "plant_x", "plant_y"}
    engine = recorded[("walking", "engine")]
    assert len(engine) == len(rows) == 4001
    for s, r in zip(engine, rows):
        assert s["time"] == float(r["time"])
        assert s["com.x"] == float(r["engine.com.x"]) and s["zmp.y"] == float(r["engine.zmp.y"])
    assert "joint.left.knee" in engine[0] and "engine.joint.left.knee" not in rows[0]
    counts, _ = rows_per_entity(main_job / "cosim" / "walking_lippfm.rrd")
    assert counts["/world/walking/engine/body/joints"] == 401, "one pose per 10 ms of 4 s"
    assert counts["/world/walking/plant_x/points"] == 401


def urdf_ankle(joints, leg, angles):
    """Ankle position relative to the hip joint by the URDF's chain (origins and axes) for
    `angles` = (hip roll, hip pitch, knee)."""
    import numpy as np

    def rot(axis, q):
        a = np.asarray(axis, float) / np.linalg.norm(axis)
        k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
        return np.eye(3) + math.sin(q) * k + (1 - math.cos(q)) * k @ k

    r, p = np.eye(3), np.zeros(3)
    for name, q in zip(("hip_roll", "hip_pitch", "knee", "ankle_pitch"), (*angles, 0.0)):
        origin, axis = joints[f"{leg}_{name}"]
        p = p + r @ np.asarray(origin if name != "hip_roll" else (0.0, 0.0, 0.0))
        r = r @ rot(axis, q)
    return p


def test_the_urdf_poses_as_the_engine_does_from_its_joint_outputs(main_job):
    """robot.urdf beside the recording: five revolute joints per leg, the paper's masses, and
    its chain posed by the recorded joint angles puts each ankle where the engine's FK does."""
    import xml.etree.ElementTree as ET

    root = ET.parse(main_job / "walking" / "robot.urdf").getroot()
    joints = {}
    for j in root.iter("joint"):
        if j.get("type") == "revolute":
            xyz = tuple(map(float, j.find("origin").get("xyz").split()))
            axis = tuple(map(float, j.find("axis").get("xyz").split()))
            joints[j.get("name")] = (xyz, axis)
    assert len(joints) == 10
    masses = sum(float(m.get("value")) for m in root.iter("mass"))
    assert masses == pytest.approx(7.0 + 2 * (1.5 + 1.5 + 0.5))
    samples = th.mcap_samples(main_job / "walking" / "push_recovery.mcap")[("walking", "engine")]
    thigh = shin = 0.28
    for s in samples[::250]:
        for leg in ("left", "right"):
            roll, pitch, flex = (s[f"joint.{leg}.{j}"] for j in ("hip_roll", "hip_pitch", "knee"))
            r = thigh * math.cos(pitch) + shin * math.cos(pitch - flex)
            fk = (thigh * math.sin(pitch) + shin * math.sin(pitch - flex), r * math.sin(roll), -r * math.cos(roll))
            assert list(urdf_ankle(joints, leg, (roll, pitch, flex))) == pytest.approx(fk, abs=1e-9)
