#!/usr/bin/env python3
"""Checks an XDMF description against the HDF5 file it names, as ParaView's readers would read
it: every DataItem of format HDF names a dataset that exists, with the XDMF's dimensions and
number type; every grid's topology, geometry and attributes agree in size; the times increase;
every snapshot group of the file has its grains grid.

  usage: xdmf_check.py RUN.xmf      (the .h5 it names, beside it)
Exit 0 when it holds, 1 with the reasons when not, 77 when h5py is missing."""
import os
import sys
import xml.etree.ElementTree as ET

try:
    import h5py
except ImportError:
    print("SKIP: python3-h5py is not installed (scripts/setup.sh installs it)")
    sys.exit(77)

TYPES = {("Float", 8): "f8", ("Float", 4): "f4", ("Int", 4): "i4", ("Int", 8): "i8",
         ("UChar", 1): "u1"}


def main(path):
    problems = []
    root = ET.parse(path).getroot()
    folder = os.path.dirname(os.path.abspath(path))
    files = {}

    def dataset(item):
        name, _, inner = item.text.strip().partition(":")
        if name not in files:
            files[name] = h5py.File(os.path.join(folder, name), "r")
        if inner not in files[name]:
            problems.append(f"{inner}: no such dataset in {name}")
            return None
        data = files[name][inner]
        dims = tuple(int(d) for d in item.get("Dimensions").split())
        if data.shape != dims:
            problems.append(f"{inner}: shape {data.shape}, the XDMF says {dims}")
        expected = TYPES.get((item.get("NumberType"), int(item.get("Precision"))))
        if expected is None or data.dtype.str.lstrip("<>|=") != expected:
            problems.append(f"{inner}: type {data.dtype}, the XDMF says "
                            f"{item.get('NumberType')} {item.get('Precision')}")
        return data

    collections = {g.get("Name"): g for g in root.iter("Grid")
                   if g.get("GridType") == "Collection"}
    if set(collections) != {"grains", "contacts"}:
        problems.append(f"collections {sorted(collections)}, expected contacts and grains")
    for name, collection in collections.items():
        times = []
        for grid in collection.findall("Grid"):
            times.append(float(grid.find("Time").get("Value")))
            topology = grid.find("Topology")
            elements = int(topology.get("NumberOfElements"))
            points = dataset(grid.find("Geometry/DataItem"))
            if points is None:
                continue
            connectivity = topology.find("DataItem")
            if connectivity is not None:
                pairs = dataset(connectivity)
                if pairs is not None:
                    if pairs.shape[0] != elements:
                        problems.append(f"{grid.get('Name')}: {pairs.shape[0]} lines, "
                                        f"NumberOfElements {elements}")
                    if pairs.size and (pairs[()].min() < 0 or pairs[()].max() >= points.shape[0]):
                        problems.append(f"{grid.get('Name')}: a line names no grain")
            elif elements != points.shape[0]:
                problems.append(f"{grid.get('Name')}: {elements} vertices, {points.shape[0]} points")
            for attribute in grid.findall("Attribute"):
                data = dataset(attribute.find("DataItem"))
                rows = points.shape[0] if attribute.get("Center") == "Node" else elements
                if data is not None and data.shape[0] != rows:
                    problems.append(f"{grid.get('Name')}/{attribute.get('Name')}: "
                                    f"{data.shape[0]} rows for {rows}")
        if times != sorted(times):
            problems.append(f"{name}: the times do not increase")
        if name == "grains":
            described = len(times)
    for name, handle in files.items():
        groups = sum(len(handle[g]) for g in ("snapshots", "survey") if g in handle)
        if groups != described:
            problems.append(f"{name} has {groups} snapshots, the grains collection {described}")
    for problem in problems:
        print("FAIL:", problem)
    print(f"{path}: {len(problems)} problems, {described} snapshots")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
