#!/usr/bin/env python3
"""Prints `pkg/Type md5` for each type named on stdin, as Debian's rospy
(genpy) computes it; types without an installed Python package (such as
apriltag_ros) are computed by genmsg from the .msg files under argv[1]."""
import importlib
import os
import sys

import genmsg
import genmsg.msg_loader
import genmsg.gentools

msg_root = sys.argv[1]
search = {}
for pkg in os.listdir(msg_root):
    d = os.path.join(msg_root, pkg, "msg")
    if os.path.isdir(d):
        search[pkg] = [d]
for line in sys.stdin:
    name = line.strip()
    if not name:
        continue
    pkg, typ = name.split("/")
    try:
        mod = importlib.import_module(pkg + ".msg")
        print(name, getattr(mod, typ)._md5sum, "rospy")
    except ImportError:
        ctx = genmsg.MsgContext.create_default()
        spec = genmsg.msg_loader.load_msg_by_type(ctx, name, search)
        genmsg.msg_loader.load_depends(ctx, spec, search)
        print(name, genmsg.gentools.compute_md5(ctx, spec), "genmsg")
