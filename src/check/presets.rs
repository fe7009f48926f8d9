//! Stage 2: named presets of real depth cameras, each with where its figures
//! were published and which are nominal. A preset fills the image size, the
//! fields of view and the range; fields written in the sensor block override
//! it. `cellc presets` lists them; docs/language.md tabulates them.

/// One device's figures, with where they were published.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Preset {
    pub name: &'static str,
    pub description: &'static str,
    pub width_px: u32,
    pub height_px: u32,
    pub fov_h_deg: f64,
    pub fov_v_deg: f64,
    pub range_m: (f64, f64),
    /// Where the figures were published.
    pub source: &'static str,
    /// Which figures are nominal, derived or chosen among several.
    pub notes: &'static str,
}

/// A depth mode of the Azure Kinect DK, which the Orbbec Femto Bolt shares.
struct Mode {
    image: (u32, u32),
    fov_deg: (f64, f64),
    range_m: (f64, f64),
}

/// NFOV unbinned, NFOV 2x2 binned, WFOV 2x2 binned, WFOV unbinned (15 fps
/// at most).
const KINECT_MODES: [Mode; 4] = [
    Mode {
        image: (640, 576),
        fov_deg: (75.0, 65.0),
        range_m: (0.5, 3.86),
    },
    Mode {
        image: (320, 288),
        fov_deg: (75.0, 65.0),
        range_m: (0.5, 5.46),
    },
    Mode {
        image: (512, 512),
        fov_deg: (120.0, 120.0),
        range_m: (0.25, 2.88),
    },
    Mode {
        image: (1024, 1024),
        fov_deg: (120.0, 120.0),
        range_m: (0.25, 2.21),
    },
];

const fn kinect_mode(
    name: &'static str,
    description: &'static str,
    mode: usize,
    source: &'static str,
) -> Preset {
    let m = &KINECT_MODES[mode];
    Preset {
        name,
        description,
        width_px: m.image.0,
        height_px: m.image.1,
        fov_h_deg: m.fov_deg.0,
        fov_v_deg: m.fov_deg.1,
        range_m: m.range_m,
        source,
        notes: "nominal operating range of the depth mode; the random error is at most 17 mm (one standard deviation), the systematic error below 11 mm + 0.1 % of the distance",
    }
}

const AZURE: &str = "Microsoft, \"Azure Kinect DK hardware specifications\" (depth camera supported operating modes)";
const FEMTO: &str =
    "Orbbec, \"Femto Bolt hardware specifications\" (the Azure Kinect DK's depth modes)";

/// The catalogue of depth cameras (pinhole sensors); `cellc presets` lists
/// it, docs/language.md tabulates it.
pub const PRESETS: &[Preset] = &[
    Preset {
        name: "kinect_v1",
        description: "Microsoft Kinect for Xbox 360 / Kinect for Windows v1, depth stream",
        width_px: 640,
        height_px: 480,
        fov_h_deg: 57.0,
        fov_v_deg: 43.0,
        range_m: (0.8, 4.0),
        source: "Microsoft, \"Kinect for Windows Sensor Components and Specifications\" (MSDN)",
        notes: "the default range (near mode: 0.4 .. 3 m)",
    },
    Preset {
        name: "kinect_v2",
        description: "Microsoft Kinect v2 (Kinect for Xbox One / Kinect for Windows v2), depth stream",
        width_px: 512,
        height_px: 424,
        fov_h_deg: 70.6,
        fov_v_deg: 60.0,
        range_m: (0.5, 4.5),
        source: "published measurements of the sensor (for example Corti et al., 2016)",
        notes: "figures measured by users, not a vendor's datasheet",
    },
    Preset {
        name: "realsense_d435",
        description: "Intel RealSense D435, depth stream",
        width_px: 848,
        height_px: 480,
        fov_h_deg: 87.0,
        fov_v_deg: 58.0,
        range_m: (0.3, 10.0),
        source: "Intel, \"Intel RealSense Product Family D400 Series Datasheet\" (337029), specification table",
        notes: "fov nominal (+-3 x +-1 deg); image 848 x 480 of up to 1280 x 720; range from the ideal 0.3 m (min-Z 0.105 m) to about 10 m",
    },
    Preset {
        name: "realsense_d455",
        description: "Intel RealSense D455, depth stream",
        width_px: 1280,
        height_px: 720,
        fov_h_deg: 87.0,
        fov_v_deg: 58.0,
        range_m: (0.6, 6.0),
        source: "Intel RealSense, D455 product page",
        notes: "the ideal range; the depth error is below 2 % at 4 m",
    },
    kinect_mode(
        "azure_kinect_nfov",
        "Microsoft Azure Kinect DK, depth mode NFOV unbinned",
        0,
        AZURE,
    ),
    kinect_mode(
        "azure_kinect_nfov_binned",
        "Microsoft Azure Kinect DK, depth mode NFOV 2x2 binned",
        1,
        AZURE,
    ),
    kinect_mode(
        "azure_kinect_wfov_binned",
        "Microsoft Azure Kinect DK, depth mode WFOV 2x2 binned",
        2,
        AZURE,
    ),
    kinect_mode(
        "azure_kinect_wfov",
        "Microsoft Azure Kinect DK, depth mode WFOV unbinned",
        3,
        AZURE,
    ),
    kinect_mode(
        "femto_bolt_nfov",
        "Orbbec Femto Bolt, depth mode NFOV unbinned",
        0,
        FEMTO,
    ),
    kinect_mode(
        "femto_bolt_nfov_binned",
        "Orbbec Femto Bolt, depth mode NFOV 2x2 binned",
        1,
        FEMTO,
    ),
    kinect_mode(
        "femto_bolt_wfov_binned",
        "Orbbec Femto Bolt, depth mode WFOV 2x2 binned",
        2,
        FEMTO,
    ),
    kinect_mode(
        "femto_bolt_wfov",
        "Orbbec Femto Bolt, depth mode WFOV unbinned",
        3,
        FEMTO,
    ),
    Preset {
        name: "basler_blaze_101",
        description: "Basler blaze-101 time-of-flight camera, depth",
        width_px: 640,
        height_px: 480,
        fov_h_deg: 67.0,
        // 2 atan(tan(67 deg / 2) * 480 / 640): square pixels.
        fov_v_deg: 52.8,
        range_m: (0.5, 5.5),
        source: "Basler, blaze-101 documentation (\"accuracy and precision\")",
        notes: "the vertical fov is derived from the published horizontal one and the image's aspect (square pixels); the calibrated range (up to 10 m uncalibrated); accuracy +-5 mm",
    },
];

pub fn preset(name: &str) -> Option<&'static Preset> {
    PRESETS.iter().find(|p| p.name == name)
}
