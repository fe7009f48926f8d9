//! Stage 2: named presets of real depth cameras. A preset fills the image
//! size, the fields of view and the range; fields written in the sensor
//! block override it. Sources are listed in docs/language.md.

/// One device's figures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Preset {
    pub name: &'static str,
    pub description: &'static str,
    pub width_px: u32,
    pub height_px: u32,
    pub fov_h_deg: f64,
    pub fov_v_deg: f64,
    pub range_m: (f64, f64),
}

pub const PRESETS: &[Preset] = &[
    Preset {
        name: "kinect_v1",
        description: "Microsoft Kinect for Xbox 360 / Kinect for Windows v1, depth stream",
        width_px: 640,
        height_px: 480,
        fov_h_deg: 57.0,
        fov_v_deg: 43.0,
        range_m: (0.8, 4.0),
    },
    Preset {
        name: "azure_kinect_nfov",
        description: "Microsoft Azure Kinect DK, depth mode NFOV unbinned",
        width_px: 640,
        height_px: 576,
        fov_h_deg: 75.0,
        fov_v_deg: 65.0,
        range_m: (0.5, 3.86),
    },
    Preset {
        name: "realsense_d435",
        description: "Intel RealSense D435, depth stream",
        width_px: 848,
        height_px: 480,
        fov_h_deg: 87.0,
        fov_v_deg: 58.0,
        range_m: (0.3, 10.0),
    },
];

pub fn preset(name: &str) -> Option<&'static Preset> {
    PRESETS.iter().find(|p| p.name == name)
}
