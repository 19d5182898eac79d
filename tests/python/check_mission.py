"""Checks ARSOn's exported missions with parsers ARSOn did not write.

    check_mission.py EXPORT_DIR CERTIFICATE_JSON

- every uav-<i>.waypoints loads with pymavlink's MAVWPLoader (QGC WPL 110): home first, take-off
  at the depot, waypoints at the altitude, landing at the depot;
- every uav-<i>.plan has the structure QGroundControl writes (fileType Plan, version 1, a
  mission of version 2 with SimpleItems, geoFence and rallyPoints of version 2), and the same
  items as the .waypoints file;
- plan.geojson reads with the geojson package, is valid, and holds the area, the holes, one
  LineString per UAV with the certificate's waypoint count, and the certificate's observation
  points;
- with shapely: no waypoint is inside a hole, no leg crosses one, every observation point lies
  in the area.

Prints one line per check and exits 1 on the first failure.
"""

import json
import sys
from pathlib import Path

import geojson
from pymavlink import mavutil, mavwp
from shapely import relate_pattern
from shapely.geometry import LineString, Point, shape

# One degree is at most 111.4 km: 1e-8 degree is about 1 mm. Plans are made in metres, where a
# straight leg is very slightly curved in degrees (under a millimetre over the legs flown).
TOL_DEG = 1e-8


def fail(msg):
    print(f"FAIL: {msg}")
    sys.exit(1)


def check(cond, msg):
    if not cond:
        fail(msg)


def crosses(hole, line):
    """Whether the line enters the hole by more than TOL_DEG."""
    inner = hole.buffer(-TOL_DEG)
    return not inner.is_empty and relate_pattern(inner, line, "T********")


def main():
    out = Path(sys.argv[1])
    cert = json.loads(Path(sys.argv[2]).read_text())
    paths = cert["paths"]
    altitude = cert["altitude_m"]

    # The geojson package rounds coordinates to 6 decimals (about 0.1 m) unless told otherwise.
    geojson.geometry.DEFAULT_PRECISION = 15
    with open(out / "plan.geojson") as f:
        plan = geojson.load(f)
    check(plan.is_valid, f"plan.geojson is not valid GeoJSON: {plan.errors()}")
    by_role = {}
    for feat in plan["features"]:
        by_role.setdefault(feat["properties"]["role"], []).append(feat)
    area = shape(by_role["area"][0]["geometry"])
    holes = [shape(h["geometry"]) for h in by_role.get("no-fly", [])]
    check(area.is_valid, "the area read back is not a valid polygon")
    check(len(holes) == cert["holes"], f"{len(holes)} holes, certificate {cert['holes']}")
    obs = by_role["observation-point"]
    check(len(obs) == cert["points"], f"{len(obs)} observation points, certificate {cert['points']}")
    area_closed = area.buffer(TOL_DEG)
    for feat in obs:
        p = shape(feat["geometry"])
        check(area_closed.contains(p), f"observation point {feat['properties']['index']} is outside the area")
        for h in holes:
            check(not h.buffer(-TOL_DEG).contains(p), f"observation point {feat['properties']['index']} is in a hole")
    lines = sorted(by_role["path"], key=lambda f: f["properties"]["uav"])
    flying = [u for u, p in enumerate(paths) if len(p) > 1]
    check([f["properties"]["uav"] for f in lines] == flying,
          f"paths of UAVs {[f['properties']['uav'] for f in lines]}, flying {flying}")
    for feat in lines:
        u = feat["properties"]["uav"]
        coords = feat["geometry"]["coordinates"]
        check(len(coords) == len(paths[u]), f"UAV {u}: {len(coords)} positions, certificate {len(paths[u])}")
    print(f"ok: plan.geojson: area, {len(holes)} hole(s), {len(obs)} observation points, {len(lines)} paths")

    legs = 0
    for u in flying:
        loader = mavwp.MAVWPLoader()
        n = loader.load(str(out / f"uav-{u}.waypoints"))
        items = [loader.wp(k) for k in range(n)]
        check(n == loader.count(), "count differs")
        home = items[0]
        check(home.command == mavutil.mavlink.MAV_CMD_NAV_WAYPOINT and home.frame == 0,
              f"UAV {u}: item 0 is not home")
        takeoff = items[1]
        check(takeoff.command == mavutil.mavlink.MAV_CMD_NAV_TAKEOFF, f"UAV {u}: item 1 is not a take-off")
        check(abs(takeoff.x - home.x) < TOL_DEG and abs(takeoff.y - home.y) < TOL_DEG,
              f"UAV {u}: take-off is not at home")
        land = items[-1]
        check(land.command == mavutil.mavlink.MAV_CMD_NAV_LAND, f"UAV {u}: the last item is not a landing")
        check(abs(land.x - home.x) < TOL_DEG and abs(land.y - home.y) < TOL_DEG,
              f"UAV {u}: it does not land at home")
        wps = [w for w in items[2:-1] if w.command == mavutil.mavlink.MAV_CMD_NAV_WAYPOINT]
        # The path without the depot it starts at: the waypoints fly the rest.
        check(len(wps) == len(paths[u]) - 1, f"UAV {u}: {len(wps)} waypoints, certificate {len(paths[u]) - 1}")
        check(all(w.frame == mavutil.mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT for w in wps),
              f"UAV {u}: a waypoint not in the relative-altitude frame")
        check(all(abs(w.z - altitude) < 1e-6 for w in wps), f"UAV {u}: a waypoint not at {altitude} m")
        route = [(home.y, home.x)] + [(w.y, w.x) for w in wps]
        for w in wps:
            p = Point(w.y, w.x)
            for h in holes:
                check(not h.buffer(-TOL_DEG).contains(p), f"UAV {u}: waypoint ({w.x}, {w.y}) is in a hole")
        for a, b in zip(route, route[1:]):
            legs += 1
            for h in holes:
                check(not crosses(h, LineString([a, b])), f"UAV {u}: leg {a} to {b} crosses a hole")

        qgc = json.loads((out / f"uav-{u}.plan").read_text())
        check(qgc.get("fileType") == "Plan" and qgc.get("version") == 1, f"UAV {u}: .plan header")
        check(qgc.get("groundStation") == "QGroundControl", f"UAV {u}: groundStation")
        mission = qgc["mission"]
        for key in ["version", "firmwareType", "vehicleType", "cruiseSpeed", "hoverSpeed", "items",
                    "plannedHomePosition"]:
            check(key in mission, f"UAV {u}: mission has no {key}")
        check(mission["version"] == 2, f"UAV {u}: mission version")
        check(len(mission["plannedHomePosition"]) == 3, f"UAV {u}: plannedHomePosition is [lat, lon, alt]")
        check(qgc["geoFence"]["version"] == 2 and qgc["rallyPoints"]["version"] == 2, f"UAV {u}: fence/rally versions")
        check(len(qgc["geoFence"]["polygons"]) == len(holes), f"UAV {u}: one exclusion fence per hole")
        for fence in qgc["geoFence"]["polygons"]:
            check(fence["inclusion"] is False and fence["version"] == 1, f"UAV {u}: fence polygon")
            check(all(len(c) == 2 for c in fence["polygon"]), f"UAV {u}: fence corners are [lat, lon]")
        plan_items = mission["items"]
        check(len(plan_items) == n - 1, f"UAV {u}: .plan has {len(plan_items)} items, .waypoints {n - 1} after home")
        for k, (it, wp) in enumerate(zip(plan_items, items[1:])):
            check(it["type"] == "SimpleItem" and it["doJumpId"] == k + 1, f"UAV {u}: item {k} kind")
            check(it["autoContinue"] is True and len(it["params"]) == 7, f"UAV {u}: item {k} fields")
            check(it["command"] == wp.command and it["frame"] == wp.frame, f"UAV {u}: item {k} differs")
            check(abs(it["params"][4] - wp.x) < TOL_DEG and abs(it["params"][5] - wp.y) < TOL_DEG,
                  f"UAV {u}: item {k} position differs")
    print(f"ok: {len(flying)} missions load with pymavlink; .plan files match; {legs} legs clear of every hole")


if __name__ == "__main__":
    main()
