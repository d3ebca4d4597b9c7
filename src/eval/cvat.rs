//! CVAT "CVAT for images 1.1" XML: filament polygons drawn on the deviation-map PNG, read into
//! face coordinates and written back out.
//!
//! Image pixel (x, y), continuous with y down from the top edge, is face point
//! u = x * pixel_size, v = (image_height - y) * pixel_size.

use crate::eval::error::EvalError;
use crate::eval::polygon::{FilamentPolygon, PolygonSet};
use std::fmt::Write as _;

/// The labels of one annotated image.
#[derive(Clone, Debug, PartialEq)]
pub struct LabelledImage {
    pub name: String,
    pub width: u32,
    pub height: u32,
    /// Polygons in face coordinates; `size` is the image extent in metres.
    pub labels: PolygonSet,
}

impl LabelledImage {
    /// An image just large enough for the face (or, without a face size, for the polygons).
    pub fn new(name: &str, labels: PolygonSet, pixel_size: f64) -> Result<Self, EvalError> {
        check_pixel_size(pixel_size)?;
        let extent = labels.size.unwrap_or_else(|| {
            let top_right = labels.polygons.iter().filter_map(FilamentPolygon::bbox);
            top_right.fold([0.0, 0.0], |e, b| [e[0].max(b[2]), e[1].max(b[3])])
        });
        let pixels = |m: f64| (m / pixel_size - 1e-9).ceil().clamp(0.0, f64::from(u32::MAX)) as u32;
        Ok(Self { name: name.to_string(), width: pixels(extent[0]), height: pixels(extent[1]), labels })
    }
}

fn check_pixel_size(pixel_size: f64) -> Result<(), EvalError> {
    if pixel_size.is_finite() && pixel_size > 0.0 {
        Ok(())
    } else {
        Err(EvalError::BadParameter { name: "pixel_size", value: pixel_size, reason: "must be positive" })
    }
}

/// Reads every `<image>` with its `<polygon>`s (other shapes are not filaments and are skipped).
/// A polygon's filament index comes from its `index` attribute, else from the last number in its
/// label name ("filament_3", "F3"); polygons with neither get the lowest free indices from the
/// bottom up, by mean height.
pub fn from_cvat_xml(xml: &str, pixel_size: f64) -> Result<Vec<LabelledImage>, EvalError> {
    check_pixel_size(pixel_size)?;
    let doc = roxmltree::Document::parse(xml).map_err(|e| EvalError::Xml(e.to_string()))?;
    let root = doc.root_element();
    if root.tag_name().name() != "annotations" {
        return Err(EvalError::NotCvat(root.tag_name().name().to_string()));
    }
    root.children().filter(|n| n.has_tag_name("image")).map(|image| read_image(&doc, image, pixel_size)).collect()
}

fn line_of(doc: &roxmltree::Document<'_>, node: roxmltree::Node<'_, '_>) -> u32 {
    doc.text_pos_at(node.range().start).row
}

fn read_image(
    doc: &roxmltree::Document<'_>,
    image: roxmltree::Node<'_, '_>,
    pixel_size: f64,
) -> Result<LabelledImage, EvalError> {
    let line = line_of(doc, image);
    let attr = |attribute: &'static str| {
        image.attribute(attribute).ok_or(EvalError::MissingAttribute { element: "image", attribute, line })
    };
    let size = |attribute: &'static str| -> Result<u32, EvalError> {
        let value = attr(attribute)?;
        value.trim().parse::<u32>().ok().filter(|v| *v > 0).ok_or_else(|| EvalError::BadValue {
            element: "image",
            attribute,
            value: value.to_string(),
            line,
            expected: "positive integer",
        })
    };
    let (name, width, height) = (attr("name")?.to_string(), size("width")?, size("height")?);

    let (mut polygons, mut indices) = (Vec::new(), Vec::new());
    for polygon in image.children().filter(|n| n.has_tag_name("polygon")) {
        let line = line_of(doc, polygon);
        let points = polygon.attribute("points").ok_or(EvalError::MissingAttribute {
            element: "polygon",
            attribute: "points",
            line,
        })?;
        let ring = parse_points(points, line)?
            .into_iter()
            .map(|[x, y]| [x * pixel_size, (f64::from(height) - y) * pixel_size])
            .collect();
        indices.push(polygon_index(polygon, line)?);
        polygons.push(FilamentPolygon { index: 0, ring });
    }

    let mut used: Vec<u32> = indices.iter().flatten().copied().collect();
    let mut unindexed: Vec<usize> = (0..polygons.len()).filter(|k| indices[*k].is_none()).collect();
    unindexed.sort_by(|a, b| polygons[*a].mean_v().total_cmp(&polygons[*b].mean_v()));
    let mut next = 1u32;
    for k in unindexed {
        while used.contains(&next) {
            next += 1;
        }
        indices[k] = Some(next);
        used.push(next);
    }
    for (polygon, index) in polygons.iter_mut().zip(indices) {
        polygon.index = index.unwrap_or(0);
        polygon.validate()?;
    }
    let size = Some([f64::from(width) * pixel_size, f64::from(height) * pixel_size]);
    Ok(LabelledImage { name, width, height, labels: PolygonSet { size, polygons } })
}

/// "x1,y1;x2,y2;..." as CVAT writes it (a trailing ';' and spaces tolerated).
fn parse_points(points: &str, line: u32) -> Result<Vec<[f64; 2]>, EvalError> {
    points
        .split(';')
        .map(str::trim)
        .filter(|p| !p.is_empty())
        .map(|p| {
            let bad = || EvalError::BadPoint { point: p.to_string(), line };
            let (x, y) = p.split_once(',').ok_or_else(bad)?;
            let num = |s: &str| s.trim().parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(bad);
            Ok([num(x)?, num(y)?])
        })
        .collect()
}

fn polygon_index(polygon: roxmltree::Node<'_, '_>, line: u32) -> Result<Option<u32>, EvalError> {
    let attribute = polygon.children().find(|n| n.has_tag_name("attribute") && n.attribute("name") == Some("index"));
    if let Some(a) = attribute {
        let text = a.text().unwrap_or("").trim();
        return text.parse::<u32>().map(Some).map_err(|_| EvalError::BadValue {
            element: "polygon",
            attribute: "index",
            value: text.to_string(),
            line,
            expected: "non-negative integer",
        });
    }
    Ok(polygon.attribute("label").and_then(last_number))
}

/// The last run of ASCII digits in a label name.
fn last_number(label: &str) -> Option<u32> {
    let end = label.rfind(|c: char| c.is_ascii_digit())? + 1;
    let start = label[..end].rfind(|c: char| !c.is_ascii_digit()).map_or(0, |i| i + 1);
    label[start..end].parse().ok()
}

/// Writes the images as a "CVAT for images 1.1" annotation file: one polygon per filament with
/// label `filament` and an `index` attribute, coordinates to 1/100 pixel as CVAT writes them.
/// To import it into a CVAT task, the task needs a polygon label `filament` with an `index`
/// attribute.
pub fn to_cvat_xml(images: &[LabelledImage], pixel_size: f64) -> Result<String, EvalError> {
    check_pixel_size(pixel_size)?;
    let mut out = String::from("<?xml version=\"1.0\" encoding=\"utf-8\"?>\n<annotations>\n  <version>1.1</version>\n");
    for (id, image) in images.iter().enumerate() {
        // Writing to a String cannot fail; the results are ignored for that reason only.
        let _ = writeln!(
            out,
            "  <image id=\"{id}\" name=\"{}\" width=\"{}\" height=\"{}\">",
            escape(&image.name),
            image.width,
            image.height
        );
        for polygon in &image.labels.polygons {
            let mut points = String::new();
            for (k, [u, v]) in polygon.ring.iter().enumerate() {
                let sep = if k == 0 { "" } else { ";" };
                let _ = write!(points, "{sep}{:.2},{:.2}", u / pixel_size, f64::from(image.height) - v / pixel_size);
            }
            let _ = writeln!(
                out,
                "    <polygon label=\"filament\" source=\"manual\" occluded=\"0\" points=\"{points}\" z_order=\"0\">\n      \
                 <attribute name=\"index\">{}</attribute>\n    </polygon>",
                polygon.index
            );
        }
        out.push_str("  </image>\n");
    }
    out.push_str("</annotations>\n");
    Ok(out)
}

fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    const PX: f64 = 0.001;

    const SAMPLE: &str = r#"<?xml version="1.0" encoding="utf-8"?>
<annotations>
  <version>1.1</version>
  <meta><task><name>wall</name></task></meta>
  <image id="0" name="deviation.png" width="430" height="1685">
    <polygon label="filament" source="manual" occluded="0" points="0.00,1685.00;430.00,1685.00;430.00,1625.00;0.00,1625.00" z_order="0">
      <attribute name="index">1</attribute>
    </polygon>
    <box label="marker" xtl="1" ytl="2" xbr="3" ybr="4"/>
    <polygon label="F7" points="0,1500;430,1500;430,1440;0,1440;"/>
    <polygon label="filament" points="0,1625; 430,1625 ;430,1560;0,1560"/>
  </image>
</annotations>"#;

    #[test]
    fn parses_polygons_into_face_coordinates() {
        let images = from_cvat_xml(SAMPLE, PX).unwrap();
        assert_eq!(images.len(), 1);
        let img = &images[0];
        assert_eq!((img.name.as_str(), img.width, img.height), ("deviation.png", 430, 1685));
        assert_eq!(img.labels.size, Some([0.43, 1.685]));
        let indices: Vec<u32> = img.labels.polygons.iter().map(|p| p.index).collect();
        // Attribute, then label name, then the lowest free index for the unnamed one.
        assert_eq!(indices, vec![1, 7, 2]);
        let first = &img.labels.polygons[0];
        assert_eq!(first.ring.len(), 4);
        assert!((first.ring[0][0] - 0.0).abs() < 1e-12 && (first.ring[0][1] - 0.0).abs() < 1e-12);
        assert!((first.ring[2][0] - 0.43).abs() < 1e-12 && (first.ring[2][1] - 0.06).abs() < 1e-12);
        assert_eq!(img.labels.polygons[1].ring.len(), 4, "trailing ';' is tolerated");
    }

    #[test]
    fn unindexed_polygons_are_numbered_bottom_up() {
        let xml = r#"<annotations><image name="a" width="10" height="100">
            <polygon label="f" points="0,10;10,10;10,0"/>
            <polygon label="f" points="0,90;10,90;10,80"/>
            <polygon label="f" points="0,50;10,50;10,40"/>
        </image></annotations>"#;
        let img = &from_cvat_xml(xml, PX).unwrap()[0];
        let indices: Vec<u32> = img.labels.polygons.iter().map(|p| p.index).collect();
        assert_eq!(indices, vec![3, 1, 2]);
    }

    #[test]
    fn export_then_import_round_trips() {
        let polygons = vec![
            FilamentPolygon {
                index: 1,
                ring: vec![[0.0, 0.0], [0.43, 0.0], [0.43, 0.0612], [0.21, 0.0655], [0.0, 0.06]],
            },
            FilamentPolygon {
                index: 2,
                ring: vec![[0.0, 0.06], [0.21, 0.0655], [0.43, 0.0612], [0.43, 0.12], [0.0, 0.1234]],
            },
        ];
        let set = PolygonSet { size: Some([0.43, 1.685]), polygons };
        let image = LabelledImage::new("map <1> & \"x\".png", set.clone(), PX).unwrap();
        assert_eq!((image.width, image.height), (430, 1685));
        let xml = to_cvat_xml(std::slice::from_ref(&image), PX).unwrap();
        let back = from_cvat_xml(&xml, PX).unwrap();
        assert_eq!(back.len(), 1);
        assert_eq!(back[0].name, image.name);
        assert_eq!(back[0].labels.size, set.size);
        for (a, b) in set.polygons.iter().zip(&back[0].labels.polygons) {
            assert_eq!(a.index, b.index);
            assert_eq!(a.ring.len(), b.ring.len());
            for (p, q) in a.ring.iter().zip(&b.ring) {
                // 1/100 pixel of 1 mm.
                assert!((p[0] - q[0]).abs() <= 0.5e-5 + 1e-12 && (p[1] - q[1]).abs() <= 0.5e-5 + 1e-12, "{p:?} {q:?}");
            }
        }
    }

    #[test]
    fn malformed_annotations_are_typed_errors() {
        assert!(matches!(from_cvat_xml("<annotations><image", PX), Err(EvalError::Xml(_))));
        assert_eq!(from_cvat_xml("<labels/>", PX), Err(EvalError::NotCvat("labels".into())));
        let no_height = "<annotations>\n<image name=\"a\" width=\"4\"/></annotations>";
        assert_eq!(
            from_cvat_xml(no_height, PX),
            Err(EvalError::MissingAttribute { element: "image", attribute: "height", line: 2 })
        );
        let bad_width = r#"<annotations><image name="a" width="-4" height="4"/></annotations>"#;
        assert!(matches!(from_cvat_xml(bad_width, PX), Err(EvalError::BadValue { value, .. }) if value == "-4"));
        let img =
            |poly: &str| format!(r#"<annotations><image name="a" width="4" height="4">{poly}</image></annotations>"#);
        let bad_point = img(r#"<polygon label="f" points="0,0;1,x;2,2"/>"#);
        assert_eq!(from_cvat_xml(&bad_point, PX), Err(EvalError::BadPoint { point: "1,x".into(), line: 1 }));
        let no_comma = img(r#"<polygon label="f" points="0,0;12;2,2"/>"#);
        assert_eq!(from_cvat_xml(&no_comma, PX), Err(EvalError::BadPoint { point: "12".into(), line: 1 }));
        let inf = img(r#"<polygon label="f" points="0,0;1,inf;2,2"/>"#);
        assert!(matches!(from_cvat_xml(&inf, PX), Err(EvalError::BadPoint { .. })));
        let no_points = img(r#"<polygon label="f"/>"#);
        assert!(matches!(from_cvat_xml(&no_points, PX), Err(EvalError::MissingAttribute { attribute: "points", .. })));
        let two = img(r#"<polygon label="f2" points="0,0;1,1"/>"#);
        assert_eq!(from_cvat_xml(&two, PX), Err(EvalError::TooFewVertices { index: 2, count: 2 }));
        let bad_index =
            img(r#"<polygon label="f" points="0,0;1,1;2,0"><attribute name="index">three</attribute></polygon>"#);
        assert!(
            matches!(from_cvat_xml(&bad_index, PX), Err(EvalError::BadValue { attribute: "index", value, .. }) if value == "three")
        );
        assert!(matches!(from_cvat_xml(&img(""), 0.0), Err(EvalError::BadParameter { name: "pixel_size", .. })));
    }

    #[test]
    fn label_numbers() {
        assert_eq!(last_number("filament_3"), Some(3));
        assert_eq!(last_number("F12"), Some(12));
        assert_eq!(last_number("layer 2 part 14b"), Some(14));
        assert_eq!(last_number("filament"), None);
    }
}
