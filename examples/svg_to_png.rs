//! Rasterizes an SVG (such as a gallery plot) to PNG with the same renderer
//! `illume plot … -o x.png` uses: `cargo run --example svg_to_png -- in.svg out.png`.

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let [_, input, output] = args.as_slice() else {
        return Err("usage: svg_to_png IN.svg OUT.png".into());
    };
    let png = illume::plot::svg_to_png(&std::fs::read_to_string(input)?)?;
    std::fs::write(output, png.bytes)?;
    Ok(())
}
