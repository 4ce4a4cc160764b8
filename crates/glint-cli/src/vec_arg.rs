//! Parsing of comma-separated numbers on the command line ("1,2,3").

use glam::Vec3;

/// Parses exactly `N` comma-separated finite numbers.
pub fn parse_numbers<const N: usize>(s: &str) -> Result<[f32; N], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != N {
        return Err(format!(
            "expected {N} comma-separated numbers, got {} in '{s}'",
            parts.len()
        ));
    }
    let mut out = [0.0f32; N];
    for (o, p) in out.iter_mut().zip(&parts) {
        let v: f32 = p.parse().map_err(|_| format!("'{p}' is not a number (in '{s}')"))?;
        if !v.is_finite() {
            return Err(format!("'{p}' is not a finite number (in '{s}')"));
        }
        *o = v;
    }
    Ok(out)
}

pub fn parse_vec3(s: &str) -> Result<Vec3, String> {
    parse_numbers::<3>(s).map(Vec3::from)
}

/// "X,Y" pixel coordinates.
pub fn parse_pixel(s: &str) -> Result<(u32, u32), String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    match parts.as_slice() {
        [x, y] => {
            let x = x
                .parse()
                .map_err(|_| format!("'{x}' is not a pixel column (a whole number >= 0)"))?;
            let y = y
                .parse()
                .map_err(|_| format!("'{y}' is not a pixel row (a whole number >= 0)"))?;
            Ok((x, y))
        }
        _ => Err(format!("expected X,Y (two whole numbers), got '{s}'")),
    }
}

/// A number printed as briefly as it round-trips ("2", "0.1", "-124").
pub fn num(x: f32) -> String {
    if x == 0.0 {
        "0".to_string() // no "-0"
    } else {
        format!("{x}")
    }
}

pub fn vec(v: Vec3) -> String {
    format!("({}, {}, {})", num(v.x), num(v.y), num(v.z))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_and_rejects() {
        assert_eq!(parse_numbers::<4>("3,0, 0,1").unwrap(), [3.0, 0.0, 0.0, 1.0]);
        assert!(parse_vec3("1,2").unwrap_err().contains("expected 3"));
        assert!(parse_vec3("1,x,2").unwrap_err().contains("'x' is not a number"));
        assert!(parse_vec3("1,inf,2").unwrap_err().contains("finite"));
        assert_eq!(parse_pixel("10,20").unwrap(), (10, 20));
        assert!(parse_pixel("10").is_err());
        assert!(parse_pixel("-1,2").is_err());
    }

    #[test]
    fn numbers_print_briefly() {
        assert_eq!(num(2.0), "2");
        assert_eq!(num(-0.0), "0");
        assert_eq!(num(0.25), "0.25");
        assert_eq!(vec(Vec3::new(-1.0, 0.0, 0.0)), "(-1, 0, 0)");
    }
}
