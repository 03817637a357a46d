//! SVG through resvg: the texts' boxes as laid out with the real font, and PNG pixels.

#![allow(dead_code)] // each user takes what it needs

use std::sync::OnceLock;

use resvg::usvg::{self, fontdb, FontdbResolver};

/// The system's fonts, sans-serif resolved to DejaVu Sans (Debian's fonts-dejavu-core).
fn fonts() -> &'static FontdbResolver {
    static FONTS: OnceLock<FontdbResolver> = OnceLock::new();
    FONTS.get_or_init(|| {
        FontdbResolver::new(|| {
            let mut db = fontdb::Database::new();
            db.load_system_fonts();
            db.set_sans_serif_family("DejaVu Sans");
            db
        })
    })
}

/// Whether the font the plots are laid out for is installed.
pub fn have_font() -> bool {
    let mut db = fontdb::Database::new();
    db.load_system_fonts();
    let found = db.faces().any(|f| f.families.iter().any(|(name, _)| name == "DejaVu Sans"));
    found
}

fn tree(svg: &str) -> Result<usvg::Tree, String> {
    let resolvers = usvg::Resolvers { font: fonts(), ..Default::default() };
    usvg::Tree::from_str(svg, &usvg::Options::default(), &resolvers).map_err(|e| e.to_string())
}

/// A text and its box `(x0, y0, x1, y1)` in the canvas, px.
pub type TextBox = (String, (f64, f64, f64, f64));

/// Every text of the document and its box, as the font lays it out.
pub fn text_boxes(svg: &str) -> Result<Vec<TextBox>, String> {
    fn walk(g: &usvg::Group, out: &mut Vec<TextBox>) {
        for node in g.children() {
            match node {
                usvg::Node::Group(g) => walk(g, out),
                usvg::Node::Text(t) => {
                    let s: String = t.chunks().iter().map(|c| c.text()).collect();
                    let b = t.abs_bounding_box();
                    out.push((s, (b.left() as f64, b.top() as f64, b.right() as f64, b.bottom() as f64)));
                }
                _ => {}
            }
        }
    }
    let mut out = Vec::new();
    walk(tree(svg)?.root(), &mut out);
    Ok(out)
}

/// The rendered image: (width, height, RGBA pixels).
pub fn pixels(svg: &str) -> Result<(u32, u32, Vec<u8>), String> {
    let tree = tree(svg)?;
    let size = tree.size().to_int_size();
    let mut pixmap = resvg::tiny_skia::Pixmap::new(size.width(), size.height()).ok_or("empty image")?;
    resvg::render(&tree, resvg::tiny_skia::Transform::default(), &mut pixmap.as_mut());
    Ok((size.width(), size.height(), pixmap.data().to_vec()))
}

/// The rendered image as PNG.
pub fn png(svg: &str) -> Result<Vec<u8>, String> {
    let tree = tree(svg)?;
    let size = tree.size().to_int_size();
    let mut pixmap = resvg::tiny_skia::Pixmap::new(size.width(), size.height()).ok_or("empty image")?;
    resvg::render(&tree, resvg::tiny_skia::Transform::default(), &mut pixmap.as_mut());
    pixmap.encode_png().map_err(|e| e.to_string())
}
