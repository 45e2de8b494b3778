#!/usr/bin/python3
"""Checks a report folder that tools/report.hpp wrote (hype_evaluate / hype_simulate --report DIR).

    tools/check_report.py DIR [--screenshot OUT.png] [--timeout SECONDS]

1. `xmllint --html --noout DIR/index.html` prints nothing and exits 0.
2. Every relative href/src of the page names a file under DIR ("#x": an id of the page); no absolute or
   scheme link ("https:", "data:", "javascript:", "/x"), no <script>, no event handler attribute, no
   style sheet but the page's own; the SVG files it uses are well-formed XML without script, NaN or inf.
3. Headless Chromium renders it (a screenshot of 1280 x 2000 px): the screenshot is not blank (at least
   1 % of its pixels differ from the most common colour, and it has at least 3 colours), and the browser
   logged no page error (a console message, a file it could not load, an error that is not on the list
   of a container's known noise, which is printed where it is ignored).

Exit code 0: every check passed; 1: one failed (the reasons on stderr); 77: checks 1 and 2 passed but
there is no headless Chromium (Debian: chromium-headless-shell), so 3 was skipped; 2: a bad command line.
Python's standard library only (no PIL): the PNG is decoded here with zlib.
"""

import argparse
import collections
import html.parser
import itertools
import operator
import os
import re
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import urllib.parse
import xml.etree.ElementTree as ET
import zlib

SKIP = 77
WINDOW = (1280, 2000)

# Attributes whose value is a URL the browser may load or follow.
URL_ATTRIBUTES = {"href", "src", "data", "poster", "action", "formaction", "background", "cite", "longdesc",
                  "xlink:href", "manifest", "ping"}
SCHEME = re.compile(r"^[A-Za-z][A-Za-z0-9+.\-]*:")
CSS_URL = re.compile(r"url\(\s*(['\"]?)(.*?)\1\s*\)|@import\s+(['\"])(.*?)\3", re.IGNORECASE)
NAN_INF = re.compile(r"(^|[^a-z])(nan|inf|infinity)([^a-z]|$)", re.IGNORECASE)

# Chromium's log lines: [prefix:LEVEL:where] message, e.g.
# [1224/233707.741049:ERROR:dbus/bus.cc:405] Failed to connect to the bus: ...
# [1224/233742.119978:INFO:CONSOLE:1] "message", source: file:///... (1)
LOG_LINE = re.compile(r"^\[(?P<prefix>[^\]]*?):(?P<level>VERBOSE\d+|INFO|WARNING|ERROR|FATAL):(?P<where>[^\]]*)\]\s?(?P<message>.*)$")
FILE_LOAD = re.compile(r"FileURLLoader::Start: (?P<url>\S+)")
SCREENSHOT_WRITTEN = re.compile(r"^\d+ bytes written to file ")

# Chromium's known harmless noise in a container without a display, D-Bus, GPU or sandbox: (pattern of
# the line, why it is harmless). Such a line is printed as ignored; any other ERROR or FATAL line fails.
KNOWN_NOISE = [
    (re.compile(r"dbus/|D-?Bus|org\.freedesktop", re.IGNORECASE), "no D-Bus in a container"),
    (re.compile(r"bluez|Floss manager|bluetooth", re.IGNORECASE), "no Bluetooth in a container"),
    (re.compile(r"vaapi|drmGetDevices|libva", re.IGNORECASE), "no video acceleration device"),
    (re.compile(r"InitializeSandbox\(\) called with multiple threads|sandbox_linux|zygote|setuid sandbox|--no-sandbox", re.IGNORECASE),
     "the sandbox is off (--no-sandbox, as root in a container)"),
    (re.compile(r"\bgpu/|ui/gl/|components/viz/|GPU process|gpu_init|GLES|ANGLE|EGL|Vulkan|SwiftShader|gl_surface|gl_display|"
                r"viz_main_impl|command_buffer", re.IGNORECASE), "no GPU (--disable-gpu)"),
    (re.compile(r"/dev/shm|shared memory|shared_memory", re.IGNORECASE), "a small /dev/shm in a container"),
    (re.compile(r"os_crypt|kwallet|libsecret|gnome-keyring|key_storage", re.IGNORECASE), "no keyring in a container"),
    (re.compile(r"device_event_log|usb_service|udev", re.IGNORECASE), "no devices in a container"),
    (re.compile(r"at-spi|atk_|AT-SPI|accessibility bus", re.IGNORECASE), "no accessibility bus in a container"),
    (re.compile(r"Fontconfig", re.IGNORECASE), "font configuration of the container"),
]


class PageScan(html.parser.HTMLParser):
    """The ids, URLs, scripts and style sheets of a page."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.ids = set()
        self.urls = []          # (where, URL)
        self.problems = []
        self.images = []        # URLs of images (checked as files too)
        self._in_style = False

    def handle_starttag(self, tag, attrs):
        self._tag(tag, attrs)
        if tag == "style":
            self._in_style = True

    def handle_startendtag(self, tag, attrs):
        self._tag(tag, attrs)

    def handle_endtag(self, tag):
        if tag == "style":
            self._in_style = False

    def handle_data(self, data):
        if self._in_style:
            self._css(data, "<style>")

    def _css(self, text, where):
        for m in CSS_URL.finditer(text):
            self.urls.append((where + " url()", m.group(2) if m.group(2) is not None else m.group(4)))

    def _tag(self, tag, attrs):
        line = self.getpos()[0]
        where = f"line {line} <{tag}>"
        if tag == "script":
            self.problems.append(f"{where}: the page has a script")
        if tag == "base":
            self.problems.append(f"{where}: <base> changes where relative links point")
        if tag == "meta" and any(k == "http-equiv" and (v or "").lower() == "refresh" for k, v in attrs):
            self.problems.append(f"{where}: a <meta http-equiv=refresh>")
        if tag == "link" and any(k == "rel" and "stylesheet" in (v or "").lower() for k, v in attrs):
            self.problems.append(f"{where}: an external style sheet (the CSS belongs in the page's <style>)")
        for key, value in attrs:
            value = value or ""
            if key == "id":
                if value in self.ids:
                    self.problems.append(f"{where}: id \"{value}\" is used twice")
                self.ids.add(value)
            elif key.startswith("on"):
                self.problems.append(f"{where}: an event handler attribute {key} (JavaScript)")
            elif key in URL_ATTRIBUTES:
                self.urls.append((f"{where} {key}", value))
                if tag == "img" and key == "src":
                    self.images.append(value)
            elif key in ("srcset", "imagesrcset"):
                for candidate in value.split(","):
                    if candidate.strip():
                        self.urls.append((f"{where} {key}", candidate.split()[0]))
            elif key == "style":
                self._css(value, f"{where} style")


def url_problem(url, folder, ids):
    """What is wrong with `url` in a page of `folder` ("" if nothing): it must be '#id' of the page or a
    relative path of a file under the folder."""
    # A browser drops ASCII space around a URL and tabs and line breaks inside it.
    u = re.sub(r"[\t\n\r]", "", url.strip(" \t\n\r\f"))
    if not u:
        return "an empty link"
    if u.startswith("#"):
        return "" if urllib.parse.unquote(u[1:]) in ids else f"'{url}' names no id of the page"
    if SCHEME.match(u):
        return f"'{url}' has a scheme (the report links only inside its folder)"
    if u.startswith("/") or u.startswith("\\"):
        return f"'{url}' is absolute (the report links only inside its folder)"
    path = urllib.parse.unquote(re.split(r"[?#]", u, maxsplit=1)[0]).replace("\\", "/")
    root = os.path.realpath(folder)
    target = os.path.realpath(os.path.join(root, path))
    if os.path.commonpath([root, target]) != root:
        return f"'{url}' leaves the report's folder"
    if not os.path.isfile(target):
        return f"'{url}' names no file in the report's folder"
    return ""


def svg_problems(path):
    """What is wrong with an SVG file the page shows: not well-formed, a script, NaN or inf."""
    try:
        tree = ET.parse(path)
    except (ET.ParseError, OSError) as e:
        return [f"{path}: not a well-formed SVG file ({e})"]
    problems = []
    for element in tree.iter():
        name = element.tag.rsplit("}", 1)[-1]
        if name == "script":
            problems.append(f"{path}: a <script>")
        for key, value in element.attrib.items():
            key = key.rsplit("}", 1)[-1]
            if key.startswith("on"):
                problems.append(f"{path}: <{name}> has an event handler attribute {key}")
            elif NAN_INF.search(value) and key not in ("id", "class"):
                problems.append(f"{path}: <{name} {key}=\"{value}\"> is NaN or infinite")
    return problems


def check_xmllint(index):
    """Check 1: xmllint --html accepts the page without a word."""
    if shutil.which("xmllint") is None:
        return ["xmllint not found (Debian: libxml2-utils)"]
    r = subprocess.run(["xmllint", "--html", "--noout", index], capture_output=True, text=True, timeout=60)
    out = (r.stdout + r.stderr).strip()
    if r.returncode != 0 or out:
        return [f"xmllint --html --noout {index} (exit code {r.returncode}):\n{out}"]
    return []


def check_links(folder, index):
    """Check 2: links, scripts and the SVG files."""
    with open(index, encoding="utf-8", errors="strict") as f:
        page = f.read()
    scan = PageScan()
    scan.feed(page)
    scan.close()
    problems = list(scan.problems)
    for where, url in scan.urls:
        problem = url_problem(url, folder, scan.ids)
        if problem:
            problems.append(f"{where}: {problem}")
    for url in sorted(set(scan.images)):
        path = urllib.parse.unquote(re.split(r"[?#]", url.strip(), maxsplit=1)[0])
        full = os.path.join(folder, path)
        if path.lower().endswith(".svg") and not url_problem(url, folder, scan.ids):
            problems += svg_problems(full)
    return problems


def find_browser():
    """The headless Chromium on PATH (Debian's chromium-headless-shell, else chromium), or None."""
    return shutil.which("chromium-headless-shell") or shutil.which("chromium")


def browser_command(browser, url, png, profile):
    """The command line that renders `url` into the screenshot `png`."""
    command = [browser]
    if "headless-shell" not in os.path.basename(browser) and "headless_shell" not in os.path.basename(browser):
        command.append("--headless")  # a full Chromium; the headless shell is headless anyway
    return command + [
        "--no-sandbox",                    # as root in a container there is no sandbox to use
        "--disable-gpu",
        "--disable-dev-shm-usage",         # a container's /dev/shm is small
        "--hide-scrollbars",
        "--no-first-run",
        "--no-default-browser-check",
        "--disable-extensions",
        "--disable-background-networking",  # no network: nothing but the page is fetched
        "--disable-component-update",
        "--disable-sync",
        "--mute-audio",
        f"--user-data-dir={profile}",
        f"--window-size={WINDOW[0]},{WINDOW[1]}",
        f"--screenshot={png}",
        "--enable-logging=stderr",
        "--v=0",
        "--vmodule=file_url_loader_factory=1",  # one line per file the page loads (FileURLLoader::Start)
        url,
    ]


def run_browser(command, env, timeout):
    """Runs the browser in a session of its own; returns (exit code, stdout, stderr), or None when it ran
    past `timeout` seconds (then it and its children are killed)."""
    p = subprocess.Popen(command, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env,
                         start_new_session=True)
    try:
        out, err = p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        p.communicate()
        return None
    try:
        os.killpg(p.pid, signal.SIGKILL)  # a child left behind by the browser, if any
    except (ProcessLookupError, PermissionError):
        pass
    return p.returncode, out.decode("utf-8", "replace"), err.decode("utf-8", "replace")


def log_problems(log, folder):
    """The page errors in Chromium's log (a list), and the lines ignored as known noise (printed)."""
    problems, loads = [], []
    root = os.path.realpath(folder)
    for line in log.splitlines():
        line = line.rstrip()
        if not line:
            continue
        if SCREENSHOT_WRITTEN.match(line):
            continue
        m = LOG_LINE.match(line)
        load = FILE_LOAD.search(line)
        if load:
            loads.append(load.group("url"))
            continue
        if m and m.group("where").startswith("CONSOLE"):
            problems.append(f"the page logged a console message: {m.group('message')}")
            continue
        if "net::ERR_" in line or "Failed to load resource" in line:
            problems.append(f"the browser failed to load a resource: {line}")
            continue
        noise = next((why for pattern, why in KNOWN_NOISE if pattern.search(line)), None)
        if noise:
            print(f"check_report: ignored ({noise}): {line}")
        elif m and m.group("level") in ("ERROR", "FATAL"):
            problems.append(f"the browser logged an error: {line}")
        else:
            print(f"check_report: note (not a page error): {line}")
    if not loads:
        print("check_report: note: this Chromium logged no file loads (FileURLLoader::Start); check 2 alone covers the links")
    for url in loads:
        parsed = urllib.parse.urlparse(url)
        path = os.path.realpath(urllib.parse.unquote(parsed.path))
        if parsed.scheme != "file":
            problems.append(f"the browser loaded {url}, not a file")
        elif os.path.commonpath([root, path]) != root:
            problems.append(f"the browser loaded {url}, outside the report's folder")
        elif not os.path.isfile(path):
            problems.append(f"the browser could not load {url}: no such file")
    return problems


def read_png(path):
    """(width, height, rows of RGB bytes) of an 8-bit RGB or RGBA PNG without interlacing."""
    with open(path, "rb") as f:
        data = f.read()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError("not a PNG file")
    pos, idat, header = 8, [], None
    while pos + 8 <= len(data):
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + length]
        pos += 12 + length
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat.append(body)
        elif kind == b"IEND":
            break
    if header is None:
        raise ValueError("no IHDR chunk")
    width, height, depth, colour, _, _, interlace = header
    if depth != 8 or colour not in (2, 6) or interlace != 0:
        raise ValueError(f"a PNG of bit depth {depth}, colour type {colour}, interlace {interlace} (8-bit RGB or RGBA wanted)")
    bpp = 3 if colour == 2 else 4
    stride = width * bpp
    raw = zlib.decompress(b"".join(idat))
    if len(raw) < height * (stride + 1):
        raise ValueError("the image data is short")
    rows, prev = [], bytes(stride)
    mask = (255).__and__
    for y in range(height):
        start = y * (stride + 1)
        kind, line = raw[start], bytearray(raw[start + 1:start + 1 + stride])
        if kind == 1:    # Sub: a running sum of each channel
            for c in range(bpp):
                line[c::bpp] = bytes(map(mask, itertools.accumulate(line[c::bpp])))
        elif kind == 2:  # Up
            line = bytearray(map(mask, map(operator.add, line, prev)))
        elif kind == 3:  # Average
            for i in range(stride):
                left = line[i - bpp] if i >= bpp else 0
                line[i] = (line[i] + ((left + prev[i]) >> 1)) & 255
        elif kind == 4:  # Paeth
            for i in range(stride):
                a = line[i - bpp] if i >= bpp else 0
                b = prev[i]
                c = prev[i - bpp] if i >= bpp else 0
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        elif kind != 0:
            raise ValueError(f"row {y} has filter type {kind}")
        if bpp == 3:
            rows.append(bytes(line))
        else:  # RGBA: the colour without its alpha
            rgb = bytearray(width * 3)
            for c in range(3):
                rgb[c::3] = line[c::4]
            rows.append(bytes(rgb))
        prev = line
    return width, height, rows


def blank_problems(png):
    """Check 3a: the screenshot shows something (1 % of its pixels not the most common colour, 3 colours)."""
    try:
        width, height, rows = read_png(png)
    except (OSError, ValueError, struct.error, zlib.error) as e:
        return [f"the screenshot {png} cannot be read: {e}"]
    if (width, height) != WINDOW:
        return [f"the screenshot is {width} x {height} px, not {WINDOW[0]} x {WINDOW[1]}"]
    colours = collections.Counter()
    for row in rows:
        colours.update(zip(row[0::3], row[1::3], row[2::3]))
    total = width * height
    common, count = colours.most_common(1)[0]
    other = (total - count) / total
    print(f"check_report: screenshot {width} x {height} px, {len(colours)} colours, {100 * other:.1f} % not the most common "
          f"#{common[0]:02x}{common[1]:02x}{common[2]:02x}")
    problems = []
    if other < 0.01:
        problems.append(f"the screenshot is blank: only {100 * other:.2f} % of its pixels differ from #{common[0]:02x}{common[1]:02x}{common[2]:02x}")
    if len(colours) < 3:
        problems.append(f"the screenshot is blank: {len(colours)} colours")
    return problems


def check_browser(browser, folder, index, screenshot, timeout):
    """Check 3: renders the page; the screenshot is not blank and the log has no page error."""
    with tempfile.TemporaryDirectory(prefix="check_report_") as tmp:
        png = os.path.join(tmp, "screenshot.png")
        env = dict(os.environ, HOME=tmp, XDG_CONFIG_HOME=os.path.join(tmp, "config"), XDG_CACHE_HOME=os.path.join(tmp, "cache"))
        url = "file://" + urllib.parse.quote(os.path.realpath(index))
        command = browser_command(browser, url, png, os.path.join(tmp, "profile"))
        result = run_browser(command, env, timeout)
        if result is None:
            return [f"Chromium did not finish in {timeout} s: {' '.join(command)}"]
        code, out, err = result
        problems = []
        if code != 0:
            problems.append(f"Chromium exited with code {code}: {' '.join(command)}\n{err.strip()}")
        problems += log_problems(err, folder)
        if not os.path.isfile(png):
            return problems + [f"Chromium wrote no screenshot ({out.strip()})"]
        problems += blank_problems(png)
        if screenshot:
            try:
                shutil.copyfile(png, screenshot)
                print(f"check_report: screenshot kept in {screenshot}")
            except OSError as e:
                problems.append(f"cannot keep the screenshot in {screenshot}: {e}")
        return problems


def main(argv):
    parser = argparse.ArgumentParser(description="Checks DIR/index.html of a hype report: HTML, links, a render in headless Chromium.")
    parser.add_argument("dir", help="the report's folder (holding index.html)")
    parser.add_argument("--screenshot", metavar="OUT.png", help="keep the screenshot in OUT.png")
    parser.add_argument("--timeout", type=float, default=60.0, metavar="SECONDS", help="the most the browser may take (default 60)")
    args = parser.parse_args(argv)
    index = os.path.join(args.dir, "index.html")
    if not os.path.isfile(index):
        print(f"check_report: FAIL: {index} is no file", file=sys.stderr)
        return 1
    problems = check_xmllint(index)
    try:
        problems += check_links(args.dir, index)
    except UnicodeDecodeError as e:
        problems.append(f"{index} is not UTF-8: {e}")
    if problems:
        for p in problems:
            print(f"check_report: FAIL: {p}", file=sys.stderr)
        return 1
    browser = find_browser()
    if browser is None:
        print("SKIP: no headless Chromium (Debian: chromium-headless-shell)")
        return SKIP
    problems = check_browser(browser, args.dir, index, args.screenshot, args.timeout)
    for p in problems:
        print(f"check_report: FAIL: {p}", file=sys.stderr)
    if not problems:
        print(f"check_report: {index} passed (xmllint, links, {os.path.basename(browser)})")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
