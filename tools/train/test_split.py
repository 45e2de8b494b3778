"""tools/train/split.json: validation by file with all three sites, every NGSIM file on exactly one
side, and no validation traffic repeated in training (with the shared data: files that replay the same
vehicles, even shifted in time and space, share their motion; the twins the split drops are detected)."""
import itertools
import json
import os
import xml.etree.ElementTree as ET

SPLIT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "split.json")
VALIDATION = {"USA_Lanker-1_2_T-1", "USA_Lanker-2_19_T-1", "USA_Peach-4_1_T-1", "USA_US101-9_1_T-1", "USA_US101-26_1_T-1"}


def split():
    with open(SPLIT) as f:
        return json.load(f)


def site(name: str) -> str:
    return name.split("-")[0]


def test_structure():
    s = split()
    assert set(s["validation"]) == VALIDATION
    assert {site(n) for n in s["validation"]} == {"USA_Lanker", "USA_Peach", "USA_US101"}
    train, val, dropped = set(s["train"]), set(s["validation"]), set(s["dropped"])
    assert len(train) == len(s["train"]) and len(val) == len(s["validation"])
    assert not (train & val) and not (train & dropped) and not (val & dropped)
    assert all(isinstance(why, str) and why for why in s["dropped"].values())


def motion_windows(path: str, width: int = 10) -> set:
    """Every vehicle's runs of `width` consecutive step displacements (1 cm), moving ones only: the same
    traffic gives the same runs wherever and whenever a file's frame and clock start."""
    out = set()
    root = ET.parse(path).getroot()
    for ob in root:
        if ob.tag not in ("obstacle", "dynamicObstacle"):
            continue
        track = {}
        for st in list(ob.iter("initialState")) + list(ob.iter("state")):
            t, p = st.find("time/exact"), st.find("position/point")
            if t is None or p is None:
                continue
            track[int(float(t.text))] = (float(p.find("x").text), float(p.find("y").text))
        ts = sorted(track)
        d = [(round(track[b][0] - track[a][0], 2), round(track[b][1] - track[a][1], 2)) for a, b in zip(ts, ts[1:]) if b == a + 1]
        for i in range(len(d) - width + 1):
            w = tuple(d[i : i + width])
            if any(abs(x) + abs(y) > 0.05 for x, y in w):
                out.add(w)
    return out


def shared_fraction(a: set, b: set) -> float:
    return len(a & b) / max(1, min(len(a), len(b)))


def test_every_file_once_and_no_validation_traffic_in_training(ngsim):
    s = split()
    names = {f[:-4] for f in os.listdir(ngsim) if f.endswith(".xml")}
    listed = s["train"] + s["validation"] + list(s["dropped"])
    assert sorted(listed) == sorted(names), "every NGSIM file must be on exactly one side"
    w = {n: motion_windows(os.path.join(ngsim, n + ".xml")) for n in names}
    # The detector finds the repeats the split drops ...
    assert shared_fraction(w["USA_Peach-4_1_T-1"], w["USA_Peach-4_5_T-1"]) > 0.9
    assert shared_fraction(w["USA_Peach-4_1_T-1"], w["USA_Peach-4_2_T-1"]) > 0.3  # 2 s later, shifted
    # ... and no training file repeats a validation file's traffic (Lanker-2_16 shares 1.5 s of
    # Lanker-2_19's, about 6 %: see split.json).
    for v, t in itertools.product(s["validation"], s["train"]):
        assert shared_fraction(w[v], w[t]) < 0.1, (v, t, shared_fraction(w[v], w[t]))
    # Nor do two training files repeat each other (a twin would count twice).
    for a, b in itertools.combinations(s["train"], 2):
        assert shared_fraction(w[a], w[b]) < 0.1, (a, b)
