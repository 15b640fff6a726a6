"""The HTML viewer (`motionstyle render --html`) in a real browser.

A bundled walk is stylised by the real `motionstyle` binary (with its time map), the style,
source and result are rendered into one HTML file, and the file is opened from disk in
headless Chromium, driven through its DevTools protocol. Checked: the page loads without
console errors or exceptions, it plays and pauses, the figures are drawn (their colours are
on the screen where the page says the figures are), two screenshots at different times
differ there, and moving the slider with the mouse moves every clip's frame, the source's
through the time map. A browser that cannot start fails the test.

Run by ctest (tests/CMakeLists.txt) with MOTIONSTYLE_BIN (the binary), MOTIONSTYLE_EXAMPLES
(the bundled clips) and MOTIONSTYLE_VIEWER_TEST_DIR (where the page, screenshots and
Chromium's log are kept for people to look at); CHROMIUM overrides /usr/bin/chromium.
Needs Debian's chromium and python3-websocket (deploy/install-deps.sh).
"""

import base64
import json
import math
import os
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import time
import unittest
import urllib.request
import zlib

import websocket

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "support"))
from motionstyle_cli import BIN, EXAMPLES, bvh_motion_value, frame_rate, run  # noqa: E402
OUT_DIR = os.environ.get("MOTIONSTYLE_VIEWER_TEST_DIR", "")
CHROMIUM = os.environ.get("CHROMIUM", "/usr/bin/chromium")
SOURCE = "dataset-2_walk_normal_001.bvh"
STYLE = "dataset-2_walk_active_001.bvh"
WIDTH, HEIGHT = 1400, 800
# Headless Chromium draws WebGL on SwiftShader, its CPU renderer (there is no GPU here).
CHROMIUM_FLAGS = [
    "--headless", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
    "--disable-quic", "--no-first-run", "--disable-background-networking",
    "--disable-component-update", "--disable-sync", "--hide-scrollbars", "--mute-audio",
    f"--window-size={WIDTH},{HEIGHT}", "--remote-debugging-port=0",
]
START_TIMEOUT_S = 30


def decode_png(data):
    """(width, height, pixels) of an 8-bit RGB or RGBA non-interlaced PNG, as Chromium writes
    its screenshots; pixels is a list of rows, each a bytes of R, G, B, A per pixel."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    pos, idat, header = 8, b"", None
    while pos < len(data):
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + length]
        pos += 12 + length
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat += body
    width, height, depth, colour, _, _, interlace = header
    assert depth == 8 and colour in (2, 6) and interlace == 0, f"unexpected PNG format {header}"
    channels = 4 if colour == 6 else 3
    raw, stride = zlib.decompress(idat), width * channels
    rows, previous = [], bytearray(stride)
    for y in range(height):
        kind, row = raw[y * (stride + 1)], bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        unfilter_row(kind, row, previous, channels)
        rows.append(bytes(row) if channels == 4 else rgb_to_rgba(row))
        previous = row
    return width, height, rows


def unfilter_row(kind, row, previous, bpp):
    """Undoes PNG filter `kind` on `row` in place, `previous` being the row above, unfiltered."""
    if kind == 0:
        return
    if kind == 2:
        row[:] = bytes((a + b) & 255 for a, b in zip(row, previous))
        return
    for i in range(len(row)):
        left = row[i - bpp] if i >= bpp else 0
        up = previous[i]
        if kind == 1:
            row[i] = (row[i] + left) & 255
        elif kind == 3:
            row[i] = (row[i] + ((left + up) >> 1)) & 255
        elif kind == 4:
            up_left = previous[i - bpp] if i >= bpp else 0
            p = left + up - up_left
            pa, pb, pc = abs(p - left), abs(p - up), abs(p - up_left)
            predictor = left if pa <= pb and pa <= pc else up if pb <= pc else up_left
            row[i] = (row[i] + predictor) & 255
        else:
            raise AssertionError(f"unknown PNG filter {kind}")


def rgb_to_rgba(row):
    out = bytearray()
    for i in range(0, len(row), 3):
        out += row[i:i + 3] + b"\xff"
    return bytes(out)


class DevTools:
    """One page of a Chromium started here, driven through the DevTools protocol: commands
    wait for their answer; every event that arrives meanwhile is kept in `events`."""

    def __init__(self, user_data_dir, log_path):
        if not os.access(CHROMIUM, os.X_OK):
            raise AssertionError(f"{CHROMIUM}: no browser to run (deploy/install-deps.sh installs chromium)")
        self.log = open(log_path, "wb")
        self.process = subprocess.Popen([CHROMIUM, *CHROMIUM_FLAGS, f"--user-data-dir={user_data_dir}", "about:blank"],
                                        stdout=self.log, stderr=subprocess.STDOUT, start_new_session=True)
        port = self._wait_for_port(os.path.join(user_data_dir, "DevToolsActivePort"), log_path)
        pages = json.load(urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=10))
        page = next(p for p in pages if p["type"] == "page")
        self.socket = websocket.create_connection(page["webSocketDebuggerUrl"], timeout=30, suppress_origin=True)
        self.next_id, self.events = 0, []

    def _wait_for_port(self, port_file, log_path):
        deadline = time.monotonic() + START_TIMEOUT_S
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                break
            if os.path.exists(port_file):
                with open(port_file) as f:
                    lines = f.read().split("\n")
                if lines[0].strip():
                    return int(lines[0])
            time.sleep(0.05)
        how = (f"exited with {self.process.returncode}" if self.process.poll() is not None
               else f"opened no DevTools port within {START_TIMEOUT_S} s")
        self.close()
        with open(log_path, "rb") as f:
            tail = f.read()[-3000:].decode(errors="replace")
        raise AssertionError(f"{CHROMIUM} did not start: it {how}; its output ends:\n{tail}")

    def send(self, method, **params):
        self.next_id += 1
        self.socket.send(json.dumps({"id": self.next_id, "method": method, "params": params}))
        while True:
            message = json.loads(self.socket.recv())
            if message.get("id") == self.next_id:
                if "error" in message:
                    raise AssertionError(f"{method}: {message['error']}")
                return message.get("result", {})
            self.events.append(message)

    def evaluate(self, expression):
        result = self.send("Runtime.evaluate", expression=expression, returnByValue=True, awaitPromise=True)
        if "exceptionDetails" in result:
            raise AssertionError(f"{expression}: {result['exceptionDetails']}")
        return result["result"].get("value")

    def wait_for(self, expression, timeout_s=20):
        """Waits until `expression` is true in the page; fails at once when the page logs an error."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.evaluate(expression):
                return
            if self.errors():
                raise AssertionError(f"the page logged errors while loading: {self.errors()}")
            time.sleep(0.05)
        raise AssertionError(f"the page never had {expression} within {timeout_s} s")

    def errors(self):
        """What the page reported as errors so far: exceptions, console.error/assert, error log entries."""
        errors = []
        for event in self.events:
            method, params = event.get("method"), event.get("params", {})
            if method == "Runtime.exceptionThrown":
                details = params["exceptionDetails"]
                errors.append(details.get("exception", {}).get("description") or details.get("text"))
            elif method == "Runtime.consoleAPICalled" and params["type"] in ("error", "assert"):
                errors.append(" ".join(str(a.get("value", a.get("description"))) for a in params["args"]))
            elif method == "Log.entryAdded" and params["entry"]["level"] == "error":
                errors.append(params["entry"]["text"])
        return errors

    def click(self, x, y):
        for kind in ("mousePressed", "mouseReleased"):
            self.send("Input.dispatchMouseEvent", type=kind, x=x, y=y, button="left", clickCount=1)

    def screenshot(self, path):
        """The page as shown, written to `path` and decoded (decode_png)."""
        data = base64.b64decode(self.send("Page.captureScreenshot", format="png")["data"])
        with open(path, "wb") as f:
            f.write(data)
        return decode_png(data)

    def close(self):
        if getattr(self, "socket", None):
            self.socket.close()
        # The browser's whole process group (its own session): helpers outlive a dead parent.
        for sig in (signal.SIGTERM, signal.SIGKILL):
            try:
                os.killpg(self.process.pid, sig)
            except ProcessLookupError:
                break
            try:
                self.process.wait(timeout=10)
                break
            except subprocess.TimeoutExpired:
                continue
        self.process.wait()
        self.log.close()


def read_time_map(path):
    with open(path) as f:
        return [float(line.split(",")[2]) for line in f.read().split("\n")[1:] if line]


def union(boxes):
    return {"x": min(b["x0"] for b in boxes), "y": min(b["y0"] for b in boxes),
            "width": max(b["x1"] for b in boxes) - min(b["x0"] for b in boxes),
            "height": max(b["y1"] for b in boxes) - min(b["y0"] for b in boxes)}


def bone_pixels(rows):
    """How many pixels are the viewer's left (red) and right (blue) bone colours, lit or shaded."""
    red = blue = 0
    for row in rows:
        for i in range(0, len(row), 4):
            r, g, b = row[i], row[i + 1], row[i + 2]
            red += r > 120 and g < 90 and b < 90 and r > 2 * g
            blue += b > 100 and r < 90 and b > r + 50
    return red, blue


def differing_pixels(a, b):
    return sum(1 for row_a, row_b in zip(a, b) for i in range(0, len(row_a), 4)
               if sum(abs(row_a[i + k] - row_b[i + k]) for k in range(3)) > 60)


class ViewerInBrowserTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        if not BIN or not EXAMPLES:
            raise AssertionError("set MOTIONSTYLE_BIN and MOTIONSTYLE_EXAMPLES (ctest does)")
        cls.started = time.monotonic()
        cls.out = OUT_DIR or tempfile.mkdtemp(prefix="viewer-test-")
        shutil.rmtree(cls.out, ignore_errors=True)
        os.makedirs(cls.out)
        cls.profile = tempfile.mkdtemp(prefix="viewer-test-chromium-")
        source, style = os.path.join(EXAMPLES, SOURCE), os.path.join(EXAMPLES, STYLE)
        stylized, time_map = os.path.join(cls.out, "stylized.bvh"), os.path.join(cls.out, "time_map.csv")
        run("stylize", "--source", source, "--style", style, "--out", stylized, "--time-map", time_map)
        layered = os.path.join(cls.out, "legs.bvh")  # the style on the legs only: the page fades the rest
        run("stylize", "--source", source, "--style", style, "--parts", "lower-body", "--out", layered)
        cls.html = os.path.join(cls.out, "viewer.html")
        run("render", "--html", cls.html, style, source, stylized, layered, "--labels", "style,source,offline,legs",
            "--source", "source", "--style", "style", "--time-map", f"offline={time_map}", "--parts", "legs=lower-body")
        cls.source_seconds = read_time_map(time_map)
        cls.addClassCleanup(shutil.rmtree, cls.profile, ignore_errors=True)
        cls.browser = DevTools(cls.profile, os.path.join(cls.out, "chromium.log"))
        cls.addClassCleanup(cls.browser.close)  # also when the rest of setUpClass fails
        cls.browser.send("Emulation.setDeviceMetricsOverride", width=WIDTH, height=HEIGHT, deviceScaleFactor=1,
                         mobile=False)
        for domain in ("Runtime", "Log", "Page", "Network"):
            cls.browser.send(f"{domain}.enable")
        cls.browser.send("Page.navigate", url="file://" + os.path.abspath(cls.html))
        cls.browser.wait_for("document.readyState === 'complete' && !!window.motionstyleViewer "
                             "&& window.motionstyleViewer.shown() !== null")
        cls.num_frames = cls.browser.evaluate(
            "JSON.parse(document.getElementById('viewer-data').textContent).clips.map((c) => c.num_frames)")
        cls.source_rate = frame_rate(source)

    @classmethod
    def tearDownClass(cls):
        print(f"\nviewer browser test: {time.monotonic() - cls.started:.1f} s; page, screenshots and "
              f"Chromium's log in {cls.out}")

    def shown(self):
        return self.browser.evaluate("window.motionstyleViewer.shown()")

    def pause(self):
        if self.browser.evaluate("document.getElementById('play').textContent") == "Pause":
            box = self.browser.evaluate("(() => { const r = document.getElementById('play')"
                                        ".getBoundingClientRect(); return [r.x + r.width / 2, r.y + r.height / 2]; })()")
            self.browser.click(*box)
        self.assertEqual(self.browser.evaluate("document.getElementById('play').textContent"), "Play")

    def slide_to(self, fraction):
        """Clicks the slider's track at `fraction` of its width, as a person would."""
        x, y, width = self.browser.evaluate(
            "(() => { const r = document.getElementById('slider').getBoundingClientRect();"
            " return [r.x, r.y + r.height / 2, r.width]; })()")
        self.browser.click(x + fraction * width, y)
        time.sleep(0.1)  # a frame or two drawn
        return self.shown()

    def test_1_plays_then_pauses(self):
        first = self.shown()["masterFrame"]
        time.sleep(0.6)
        self.assertNotEqual(self.shown()["masterFrame"], first, "the viewer does not play on opening")
        self.pause()
        paused = self.shown()["masterFrame"]
        time.sleep(0.4)
        self.assertEqual(self.shown()["masterFrame"], paused, "the viewer goes on after Pause")

    def test_2_slider_moves_every_frame_source_through_the_time_map(self):
        self.pause()
        total = self.browser.evaluate("window.motionstyleViewer.masterFrames")
        shown = []
        for fraction in (0.25, 0.75):
            state = self.slide_to(fraction)
            self.assertAlmostEqual(state["masterFrame"] / (total - 1), fraction, delta=0.04,
                                   msg=f"clicking the slider at {fraction:.0%} of its track")
            readout = self.browser.evaluate("[0, 1, 2, 3].map((i) => Number(document.getElementById('frame-' + i)"
                                            ".dataset.frame))")
            self.assertEqual(readout, state["frames"], "the frames table says other frames than are drawn")
            style, source, offline = state["frames"][:3]
            master = state["masterFrame"]  # the clips are all at 30 frames/s: their own frames are the clock's
            self.assertEqual([style, offline], [min(master, self.num_frames[0] - 1), min(master, self.num_frames[2] - 1)])
            # The page rounds halves up, as JavaScript's Math.round does.
            self.assertEqual(source, math.floor(self.source_seconds[offline] * self.source_rate + 0.5),
                             f"offline frame {offline} came from source time {self.source_seconds[offline]} s")
            shown.append(state["frames"])
        for clip in range(3):
            self.assertLess(shown[0][clip], shown[1][clip], f"clip {clip} did not move with the slider")

    def test_3_figures_drawn_and_moving(self):
        self.pause()
        shots, boxes = [], []
        for name, fraction in (("early", 0.3), ("late", 0.6)):
            self.slide_to(fraction)
            boxes += self.browser.evaluate("window.motionstyleViewer.figureBoxes()")
            shots.append((name, self.browser.screenshot(os.path.join(self.out, f"viewer_{name}.png"))))
        # Where the figures are at either time, as the page projects them, within the view.
        view = self.browser.evaluate("(() => { const r = document.querySelector('#view canvas')"
                                     ".getBoundingClientRect(); return [r.left, r.top, r.right, r.bottom]; })()")
        region = union(boxes)
        x0, y0 = max(int(region["x"]), int(view[0])), max(int(region["y"]), int(view[1]))
        x1 = min(int(region["x"] + region["width"]) + 1, int(view[2]))
        y1 = min(int(region["y"] + region["height"]) + 1, int(view[3]))
        self.assertGreater((x1 - x0) * (y1 - y0), 100 * 100, f"figures too small or off the view: {region}")
        crops = []
        for name, (width, height, rows) in shots:
            self.assertEqual((width, height), (WIDTH, HEIGHT))
            crop = [row[4 * x0:4 * x1] for row in rows[y0:y1]]
            red, blue = bone_pixels(crop)
            self.assertGreater(red, 150, f"{name}: hardly any red (left) bone pixels where the figures are")
            self.assertGreater(blue, 150, f"{name}: hardly any blue (right) bone pixels where the figures are")
            crops.append(crop)
        changed, area = differing_pixels(*crops), (x1 - x0) * (y1 - y0)
        self.assertGreater(changed, 0.01 * area, f"only {changed} of {area} pixels differ where the figures are")

    def test_4_body_parts_fade_the_bones_outside_them(self):
        colours = [self.browser.evaluate(f"window.motionstyleViewer.boneColours({i})") for i in (2, 3)]
        styles = self.browser.evaluate(
            "JSON.parse(document.getElementById('viewer-data').textContent).clips.map((c) => c.styles)")
        self.assertIsNone(styles[2], "a clip without --parts carries no style shares")
        self.assertEqual(len(styles[3]), len(colours[1]))
        full = {0xd62728, 0x1f77b4, 0x505050}
        self.assertTrue(all(c in full for c in colours[0]), "the whole-body output has faded bones")
        legs = [c for c, w in zip(colours[1], styles[3]) if w == 1]
        rest = [c for c, w in zip(colours[1], styles[3]) if w == 0]
        self.assertTrue(legs and rest, f"lower-body should have bones in and out of it: {styles[3]}")
        self.assertTrue(all(c in full for c in legs), "a leg bone is faded")
        self.assertEqual(set(rest), {0xd0d0d0}, "a bone outside the parts is not the pale source grey")
        self.assertIn("legs: ", self.browser.evaluate("document.getElementById('files').textContent"))
        self.assertIn("(style on lower-body)", self.browser.evaluate("document.getElementById('files').textContent"))
        self.browser.screenshot(os.path.join(self.out, "viewer_parts.png"))

    def test_5_no_console_errors_nothing_from_the_network(self):
        self.browser.evaluate("1")  # collect what arrived
        self.assertEqual(self.browser.errors(), [], "the page logged errors")
        requests = [e["params"]["request"]["url"] for e in self.browser.events
                    if e.get("method") == "Network.requestWillBeSent"]
        self.assertTrue(requests, "no request seen at all: is the Network domain reporting?")
        self.assertEqual([url for url in requests if not url.startswith(("file:", "data:", "blob:"))], [],
                         "the page is not self-contained")


class RenderHtmlErrorsTest(unittest.TestCase):
    """Bad input to `render --html` is refused, naming the file and what was expected."""

    def render_fails(self, *args):
        result = subprocess.run([BIN, "render", "--html", os.path.join(self.out, "never.html"), *args],
                                capture_output=True, text=True)
        self.assertEqual(result.returncode, 1, result.stdout + result.stderr)
        self.assertFalse(os.path.exists(os.path.join(self.out, "never.html")))
        return result.stderr

    def setUp(self):
        self.out = tempfile.mkdtemp(prefix="viewer-errors-")
        self.source, self.style = os.path.join(EXAMPLES, SOURCE), os.path.join(EXAMPLES, STYLE)

    def tearDown(self):
        shutil.rmtree(self.out, ignore_errors=True)

    def write_map(self, rows):
        path = os.path.join(self.out, "map.csv")
        with open(path, "w") as f:
            f.write("output_frame,output_seconds,source_seconds\n")
            f.writelines(f"{i},{i / 30},{i / 30}\n" for i in range(rows))
        return path

    def test_time_map_rows_must_match_the_clip(self):
        frames = int(bvh_motion_value(self.style, "Frames"))
        error = self.render_fails(self.source, self.style, "--source", self.source,
                                  "--time-map", f"{self.style}={self.write_map(frames - 1)}")
        self.assertIn(f"map.csv: expected {frames} rows, one per frame of {self.style}, got {frames - 1}", error)

    def test_parts_must_name_a_clip_and_known_parts(self):
        error = self.render_fails(self.source, "--parts", "lower-body")
        self.assertIn("--parts: expected CLIP=PARTS", error)
        error = self.render_fails(self.source, "--parts", f"{self.source}=legs,torso")
        self.assertIn("unknown body part 'torso'", error)
        error = self.render_fails(self.source, "--parts", f"{self.style}=legs")
        self.assertIn(f"--parts '{self.style}': expected one of the clips drawn", error)

    def test_time_map_needs_the_source_among_the_clips(self):
        error = self.render_fails(self.style, "--source", self.source, "--time-map", f"{self.style}={self.write_map(3)}")
        self.assertIn(f"--source '{self.source}': expected one of the clips drawn", error)


class RenderHtmlStyleDistanceTest(unittest.TestCase):
    """`render --html --style-reference` puts evaluate's style distance into the page's report."""

    def test_the_report_carries_the_style_distance(self):
        data = os.environ.get("MOTIONSTYLE_DATA", "")
        walks = os.path.join(data, "bandai", "dataset-2")
        if not os.path.isdir(walks):
            self.skipTest(f"real motion capture not found at '{data}': set MOTIONSTYLE_DATA to run this test")
        out = tempfile.mkdtemp(prefix="viewer-distance-")
        try:
            source, style = os.path.join(EXAMPLES, SOURCE), os.path.join(EXAMPLES, STYLE)
            page = os.path.join(out, "viewer.html")
            run("render", "--html", page, style, source, "--source", source, "--style", style,
                "--style-reference", os.path.join(walks, "dataset-2_walk_active_00*.bvh"))
            with open(page) as f:
                html = f.read()
            start = html.index('id="viewer-data">') + len('id="viewer-data">')
            report = json.loads(html[start:html.index("</script>", start)])["report"]
            distance = report["style_distance"]
            self.assertIsNotNone(distance)
            self.assertGreaterEqual(len(distance["reference_files"]), 2)
            style_d, source_d = distance["clips"]["0"]["normalised"], distance["clips"]["1"]["normalised"]
            print(f"style distance: style clip {style_d:.2f}, source {source_d:.2f}")
            self.assertAlmostEqual(source_d, 1.0, places=6)   # the source is the neutral set: 1 by construction
            self.assertLess(style_d, 0.5)                     # a real walk of the style is near 0
        finally:
            shutil.rmtree(out, ignore_errors=True)


if __name__ == "__main__":
    unittest.main()
