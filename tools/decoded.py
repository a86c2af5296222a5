"""Field-for-field comparison of messages decoded by mcap-ros2-support with expected values
(JSON from serde_json), shared by check_cdr.py and check_mcap.py."""
import math


def plain(v):
    if isinstance(v, (bytes, bytearray)):
        return list(v)
    if isinstance(v, (list, tuple)):
        return [plain(x) for x in v]
    if hasattr(v, "__slots__") or hasattr(v, "__dict__"):
        names = getattr(v, "__slots__", None) or list(vars(v))
        return {n: plain(getattr(v, n)) for n in names if not n.startswith("_")}
    return v


def diff(path, got, want, out):
    if isinstance(want, dict):
        if not isinstance(got, dict):
            out.append(f"{path}: decoded {got!r}, expected a message")
            return
        if set(got) != set(want):
            out.append(f"{path}: fields {sorted(got)} != {sorted(want)}")
        for k in want:
            if k in got:
                diff(f"{path}.{k}", got[k], want[k], out)
    elif isinstance(want, list):
        if not isinstance(got, list) or len(got) != len(want):
            out.append(f"{path}: {got!r} != {want!r}")
            return
        for i, (g, w) in enumerate(zip(got, want)):
            diff(f"{path}[{i}]", g, w, out)
    elif want is None:
        # serde_json writes non-finite floats as null
        if not (isinstance(got, float) and not math.isfinite(got)):
            out.append(f"{path}: {got!r} != non-finite")
    elif isinstance(want, float) or isinstance(got, float):
        if not (got == want or (math.isnan(got) and math.isnan(want))):
            out.append(f"{path}: {got!r} != {want!r}")
    elif got != want:
        out.append(f"{path}: {got!r} != {want!r}")
