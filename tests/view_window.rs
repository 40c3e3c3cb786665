//! `canopy view` in a real window: an X server (Xvfb) with no window
//! manager, the viewer opened on a run, keys sent to it (xdotool), the
//! screen grabbed (xwd) and read back. Built only with `--features view`
//! (scripts/test.sh runs it so, after scripts/setup/x11.sh); a missing Xvfb,
//! xdotool or xwd is a failure, not a skip.
#![cfg(feature = "view")]

use canopy::mission::{run_mission, MissionConfig, RunOptions};
use std::io::Read;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// A child killed when dropped, so a failing assertion leaves nothing behind.
struct Guard(Child);
impl Drop for Guard {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

const W: u32 = 1600;
const H: u32 = 1100;

/// Starts Xvfb on a display it picks itself (`-displayfd`); returns it and
/// the display name.
fn xvfb() -> (Guard, String) {
    let mut child = Command::new("Xvfb")
        .args(["-displayfd", "1", "-screen", "0"])
        .arg(format!("{W}x{H}x24"))
        .args(["-nolisten", "tcp"])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("Xvfb is not installed: run scripts/setup/x11.sh (Debian `xvfb`)");
    let mut out = child.stdout.take().expect("Xvfb stdout");
    let mut num = String::new();
    let mut buf = [0u8; 1];
    while out.read(&mut buf).map_or(false, |n| n == 1) && buf[0] != b'\n' {
        num.push(buf[0] as char);
    }
    assert!(!num.trim().is_empty(), "Xvfb printed no display number");
    (Guard(child), format!(":{}", num.trim()))
}

fn tool(display: &str, prog: &str, args: &[&str]) -> std::process::Output {
    Command::new(prog)
        .args(args)
        .env("DISPLAY", display)
        .output()
        .unwrap_or_else(|e| panic!("{prog} is not installed ({e}): run scripts/setup/x11.sh"))
}

/// An RGB screen grab from an XWD file (ZPixmap, 24/32 bits per pixel).
struct Grab {
    w: usize,
    h: usize,
    rgb: Vec<[u8; 3]>,
}

fn parse_xwd(b: &[u8]) -> Grab {
    let u = |i: usize| u32::from_be_bytes(b[i * 4..i * 4 + 4].try_into().unwrap()) as usize;
    let (header, format, w, h) = (u(0), u(2), u(4), u(5));
    let (byte_order, bpp, bpl, ncolors) = (u(7), u(11), u(12), u(19));
    let masks = [u(14), u(15), u(16)];
    assert_eq!(format, 2, "not a ZPixmap");
    assert!(bpp == 32 || bpp == 24, "{bpp} bits per pixel");
    let data = &b[header + ncolors * 12..];
    assert!(data.len() >= bpl * h, "XWD cut short");
    let mut rgb = Vec::with_capacity(w * h);
    for y in 0..h {
        for x in 0..w {
            let o = y * bpl + x * bpp / 8;
            let mut px = [0u8; 4];
            px[..bpp / 8].copy_from_slice(&data[o..o + bpp / 8]);
            let v = if byte_order == 0 {
                u32::from_le_bytes(px)
            } else {
                u32::from_be_bytes(px) >> (32 - bpp)
            } as usize;
            let ch = |m: usize| ((v & m) >> m.trailing_zeros()) as u8;
            rgb.push([ch(masks[0]), ch(masks[1]), ch(masks[2])]);
        }
    }
    Grab { w, h, rgb }
}

fn grab(display: &str) -> Grab {
    let o = tool(display, "xwd", &["-root", "-silent"]);
    assert!(o.status.success(), "xwd failed");
    parse_xwd(&o.stdout)
}

/// How many pixels are (nearly) this colour.
fn near(g: &Grab, c: [u8; 3]) -> usize {
    g.rgb
        .iter()
        .filter(|p| (0..3).all(|i| p[i].abs_diff(c[i]) <= 6))
        .count()
}

fn wait_for_window(display: &str, viewer: &mut Guard) -> String {
    let start = Instant::now();
    loop {
        if let Ok(Some(st)) = viewer.0.try_wait() {
            let mut err = String::new();
            if let Some(e) = viewer.0.stderr.as_mut() {
                let _ = e.read_to_string(&mut err);
            }
            panic!("canopy view exited ({st}) before its window showed: {err}");
        }
        let o = tool(display, "xdotool", &["search", "--name", "canopy view"]);
        let id = String::from_utf8_lossy(&o.stdout);
        if let Some(id) = id.lines().next().filter(|l| !l.trim().is_empty()) {
            return id.trim().to_string();
        }
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "no viewer window after 60 s"
        );
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// Grabs until the screen holds the viewer's picture (the first frames of
/// a new GL window can be black).
fn settled(display: &str, ok: impl Fn(&Grab) -> bool) -> Grab {
    let start = Instant::now();
    loop {
        let g = grab(display);
        if ok(&g) || start.elapsed() > Duration::from_secs(30) {
            return g;
        }
        std::thread::sleep(Duration::from_millis(300));
    }
}

#[test]
fn the_viewer_opens_a_window_shows_the_run_and_follows_the_keys() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("run");
    let cfg = MissionConfig {
        max_time: 60.0,
        ..MissionConfig::default()
    };
    let opts = RunOptions {
        out: Some(dir.clone()),
        trace: true,
        progress: false,
        ..RunOptions::default()
    };
    run_mission(cfg, opts).expect("a short default run");
    assert!(Path::new(&dir).join("trace.jsonl").is_file());

    let (_x, display) = xvfb();
    let mut viewer = Guard(
        Command::new(env!("CARGO_BIN_EXE_canopy"))
            .args(["view", dir.to_str().unwrap(), "--tick", "0"])
            .env("DISPLAY", &display)
            .env_remove("WAYLAND_DISPLAY")
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start canopy view"),
    );
    let win = wait_for_window(&display, &mut viewer);

    // The map panel's page and floor, the legend's and tree's ink: the
    // window shows the run, not a blank or black surface.
    let white = [255, 255, 255];
    let first = settled(&display, |g| near(g, white) > (g.w * g.h) / 10);
    assert_eq!((first.w, first.h), (W as usize, H as usize));
    let blank = near(&first, white) as f64 / (first.w * first.h) as f64;
    assert!(
        blank > 0.1 && blank < 0.97,
        "the window is {:.0} % white",
        blank * 100.0
    );
    let black = near(&first, [0, 0, 0]) as f64 / (first.w * first.h) as f64;
    assert!(black < 0.5, "the window is {:.0} % black", black * 100.0);

    // End: the last tick. The picture changes (the robot moved, the tick
    // label changed). With no window manager the window takes the focus
    // itself; keys sent to a window directly (XSendEvent) are ignored by
    // winit, so they are typed (XTEST) into the focused one.
    let o = tool(&display, "xdotool", &["windowfocus", "--sync", &win]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = tool(&display, "xdotool", &["key", "End"]);
    assert!(o.status.success());
    let before = first.rgb.clone();
    let after = settled(&display, |g| {
        g.rgb.iter().zip(&before).filter(|(a, b)| a != b).count() > 200
    });
    let changed = after
        .rgb
        .iter()
        .zip(&before)
        .filter(|(a, b)| a != b)
        .count();
    assert!(changed > 200, "End changed {changed} pixels");

    // Q closes the window and ends the process cleanly.
    let o = tool(&display, "xdotool", &["key", "q"]);
    assert!(o.status.success());
    let start = Instant::now();
    let status = loop {
        if let Some(s) = viewer.0.try_wait().unwrap() {
            break s;
        }
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "the viewer did not exit after its window closed"
        );
        std::thread::sleep(Duration::from_millis(100));
    };
    assert!(status.success(), "canopy view exited with {status}");
}
