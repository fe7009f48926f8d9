//! Stage 2: named presets of real depth cameras, safety laser scanners and
//! light curtains, each with where its figures were published and which are
//! nominal. A preset fills the projection, the image size or beams, the
//! fields of view and the range, and the response time and detection
//! capability where published; fields written in the sensor block override
//! it. `cellc presets` lists them; docs/language.md tabulates them.

/// One device's figures, with where they were published.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Preset {
    pub name: &'static str,
    pub description: &'static str,
    /// What the device measures: `depth` or `presence`.
    pub kind: &'static str,
    /// How its pixels make rays.
    pub beams: Beams,
    /// A camera's image; a scanner's beams by 1 plane (from its range and
    /// step); a light grid's beams by 1 (0 beams: the length is the
    /// installation's).
    pub width_px: u32,
    pub height_px: u32,
    /// A camera's fields of view; a scanner's angular range and beam height.
    pub fov_h_deg: f64,
    pub fov_v_deg: f64,
    /// The range; for a light curtain the largest emitter-receiver distance
    /// (0 when not published: the installation's).
    pub range_m: (f64, f64),
    /// The response time t1 of ISO 13855, when published.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub response_ms: Option<f64>,
    /// The detection capability d of ISO 13855.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub detection_mm: Option<f64>,
    /// Where the figures were published.
    pub source: &'static str,
    /// Which figures are nominal, derived or chosen among several.
    pub notes: &'static str,
}

/// How a preset's pixels make rays.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Beams {
    /// A camera.
    Pinhole,
    /// A scanner's fan of beams `step_deg` apart in one plane.
    Fan { step_deg: f64 },
    /// A light curtain or grid: beams `spacing_mm` apart; a grid's length
    /// is fixed (`length_mm`), a curtain's is chosen.
    Parallel {
        spacing_mm: f64,
        length_mm: Option<f64>,
    },
}

/// The fields a depth camera does not set.
const CAMERA: Preset = Preset {
    name: "",
    description: "",
    kind: "depth",
    beams: Beams::Pinhole,
    width_px: 0,
    height_px: 0,
    fov_h_deg: 0.0,
    fov_v_deg: 0.0,
    range_m: (0.0, 0.0),
    response_ms: None,
    detection_mm: None,
    source: "",
    notes: "",
};

/// A 2-D safety laser scanner of 275 deg with beams `step_deg` apart and a
/// protective field reaching `field_m`.
const fn scanner(
    name: &'static str,
    description: &'static str,
    step_deg: f64,
    field_m: f64,
    response_ms: Option<f64>,
    source: &'static str,
    notes: &'static str,
) -> Preset {
    Preset {
        name,
        description,
        kind: "depth",
        beams: Beams::Fan { step_deg },
        width_px: (275.0 / step_deg + 0.5) as u32,
        height_px: 1,
        fov_h_deg: 275.0,
        // A square angular pixel: the beam as high as the step (not published).
        fov_v_deg: step_deg,
        range_m: (0.0, field_m),
        response_ms,
        detection_mm: None,
        source,
        notes,
    }
}

/// A light curtain of resolution `resolution_mm` (its beam spacing and its
/// detection capability), or a multi-beam light grid of `n` beams.
const fn curtain(
    name: &'static str,
    description: &'static str,
    spacing_mm: f64,
    beams: u32,
    notes: &'static str,
) -> Preset {
    Preset {
        name,
        description,
        kind: "presence",
        beams: Beams::Parallel {
            spacing_mm,
            length_mm: if beams == 0 {
                None
            } else {
                Some(spacing_mm * beams as f64)
            },
        },
        width_px: beams,
        height_px: 1,
        fov_h_deg: 0.0,
        fov_v_deg: 0.0,
        range_m: (0.0, 0.0),
        response_ms: None,
        detection_mm: Some(spacing_mm),
        source: LIGHT_CURTAINS,
        notes,
    }
}

const LIGHT_CURTAINS: &str = "typical figures of light curtains and grids (resolutions 14 and 30 mm, grids of 2 to 4 beams at 500 to 300 mm) and ISO 13855's beam heights for multi-beam grids; check the vendor's datasheet (for example SICK deTec4, Pilz PSENopt)";
const PSENSCAN: &str = "Pilz psen_scan_v2 driver README (275 deg, 0.1 deg default resolution, 3.0 or 5.5 m safety zone, 62 ms response)";
const SCANNER_NOTES: &str = "the beam height is not published: cellc takes it equal to the step (override with `scan beam`); the detection capability is configured on the device (`detects`, 70 mm when not given)";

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
        ..CAMERA
    }
}

const AZURE: &str = "Microsoft, \"Azure Kinect DK hardware specifications\" (depth camera supported operating modes)";
const FEMTO: &str =
    "Orbbec, \"Femto Bolt hardware specifications\" (the Azure Kinect DK's depth modes)";

/// The catalogue; `cellc presets` lists it, docs/language.md tabulates it.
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
        ..CAMERA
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
        ..CAMERA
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
        ..CAMERA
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
        ..CAMERA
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
        ..CAMERA
    },
    scanner(
        "sick_microscan3",
        "SICK microScan3 safety laser scanner (the 5.5 m type)",
        0.1667,
        5.5,
        None,
        "SICK sick_safetyscanners driver README and issues (275 deg, 0.1667 deg in the driver's output; protective fields of 4, 5.5 or 9 m by type, data to 40 m)",
        SCANNER_NOTES,
    ),
    scanner(
        "sick_nanoscan3",
        "SICK nanoScan3 safety laser scanner",
        0.1667,
        3.0,
        None,
        "SICK datasheet NANS3-CAAZ30AN1 (275 deg from -47.5 to 227.5 deg; 3 m protective field, 10 m warning field)",
        SCANNER_NOTES,
    ),
    scanner(
        "pilz_psenscan_3",
        "Pilz PSENscan safety laser scanner, 3.0 m safety zone (PSEN sc L/M 3.0)",
        0.1,
        3.0,
        Some(62.0),
        PSENSCAN,
        SCANNER_NOTES,
    ),
    scanner(
        "pilz_psenscan_5_5",
        "Pilz PSENscan safety laser scanner, 5.5 m safety zone (PSEN sc L/M 5.5)",
        0.1,
        5.5,
        Some(62.0),
        PSENSCAN,
        SCANNER_NOTES,
    ),
    curtain(
        "light_curtain_14mm",
        "safety light curtain, finger protection (14 mm resolution)",
        14.0,
        0,
        "the beam spacing is the resolution; the length (`beams`) and the emitter-receiver distance (`range`) are the installation's",
    ),
    curtain(
        "light_curtain_30mm",
        "safety light curtain, hand protection (30 mm resolution)",
        30.0,
        0,
        "the beam spacing is the resolution; the length (`beams`) and the emitter-receiver distance (`range`) are the installation's",
    ),
    curtain(
        "light_grid_2_beam",
        "multi-beam safety light grid for body protection, 2 beams 500 mm apart",
        500.0,
        2,
        "mounted with its lowest point 150 mm above the floor its beams are at ISO 13855's 400 and 900 mm",
    ),
    curtain(
        "light_grid_3_beam",
        "multi-beam safety light grid for body protection, 3 beams 400 mm apart",
        400.0,
        3,
        "mounted with its lowest point 100 mm above the floor its beams are at ISO 13855's 300, 700 and 1100 mm",
    ),
    curtain(
        "light_grid_4_beam",
        "multi-beam safety light grid for body protection, 4 beams 300 mm apart",
        300.0,
        4,
        "mounted with its lowest point 150 mm above the floor its beams are at ISO 13855's 300, 600, 900 and 1200 mm",
    ),
];

impl Preset {
    /// The figures the preset sets, as `cellc presets` and
    /// docs/language.md write them.
    pub fn figures(&self) -> String {
        let n = |x: f64| crate::check::format_number(x);
        let mut out = match self.beams {
            Beams::Pinhole => format!(
                "{} x {} px, {} x {} deg, {} .. {} m",
                self.width_px,
                self.height_px,
                n(self.fov_h_deg),
                n(self.fov_v_deg),
                n(self.range_m.0),
                n(self.range_m.1)
            ),
            Beams::Fan { step_deg } => format!(
                "scan {} deg, step {} deg ({} beams), {} .. {} m",
                n(self.fov_h_deg),
                n(step_deg),
                self.width_px,
                n(self.range_m.0),
                n(self.range_m.1)
            ),
            Beams::Parallel {
                spacing_mm,
                length_mm,
            } => match length_mm {
                Some(length) => format!(
                    "{} beams {} mm apart ({} mm)",
                    self.width_px,
                    n(spacing_mm),
                    n(length)
                ),
                None => format!("beams {} mm apart", n(spacing_mm)),
            },
        };
        if let Some(ms) = self.response_ms {
            out += &format!(", response {} ms", n(ms));
        }
        if let Some(mm) = self.detection_mm {
            out += &format!(", detects {} mm", n(mm));
        }
        out
    }
}

pub fn preset(name: &str) -> Option<&'static Preset> {
    PRESETS.iter().find(|p| p.name == name)
}
