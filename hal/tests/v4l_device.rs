//! The V4L2 driver on a real device: skips (with the reason printed) when
//! the build has no `v4l` feature or the machine no camera.

#[test]
fn v4l_device_captures_a_frame_or_skips() {
    let devices: Vec<_> = std::fs::read_dir("/dev")
        .map(|d| {
            d.filter_map(|e| e.ok())
                .map(|e| e.path())
                .filter(|p| p.to_string_lossy().starts_with("/dev/video"))
                .collect()
        })
        .unwrap_or_default();
    if devices.is_empty() {
        eprintln!("SKIPPED v4l_device_captures_a_frame_or_skips: no /dev/video* on this machine");
        return;
    }
    #[cfg(not(feature = "v4l"))]
    {
        eprintln!(
            "SKIPPED v4l_device_captures_a_frame_or_skips: {} present but built without \
             the v4l feature (cargo test -p sge-hal --features v4l)",
            devices[0].display()
        );
    }
    #[cfg(feature = "v4l")]
    {
        use sge_hal::camera::v4l::{probe, V4lCamera};
        use sge_hal::camera::{FrameSource, PixelFormat};
        let dev = &devices[0];
        let info = match probe(dev) {
            Ok(i) => i,
            Err(e) => {
                eprintln!("SKIPPED v4l_device_captures_a_frame_or_skips: {e}");
                return;
            }
        };
        eprintln!("{info:?}");
        let fmt = if info.formats.iter().any(|f| f.fourcc == "YUYV") {
            PixelFormat::Yuyv
        } else {
            PixelFormat::Mjpeg
        };
        let mut cam = V4lCamera::new(dev, 640, 480, fmt);
        let format = cam.open().unwrap();
        let mut buf = vec![0u8; format.frame_len()];
        let info = cam.read(&mut buf).unwrap();
        assert_eq!(info.len, format.frame_len());
    }
}
