//! What stands between an `objfile` and the OBJ reader (`tobj`), so that the memory the reader
//! takes stays bounded: `tobj` reads each line into one `String`, however long (a 3 GB sparse file
//! of zeros is one 3 GB line), and stores every vertex and face before its caller can count them.
//!
//! [`ObjGuard`] hands the reader the file one line at a time and refuses, with a reason, a line
//! longer than its limit, a file longer than its limit (the size the file system reports is checked
//! before, this catches a file that grows), and a vertex, face or triangle more than the limits
//! allow: before the reader has seen the line, so before it stores the element.

use std::io::{self, BufRead, Read};

use super::limits::Limits;

/// A line-by-line reader that enforces the `objfile` limits of [`Limits`].
pub struct ObjGuard<R> {
    inner: R,
    /// The current line (with its `\n`), and how much of it the reader has consumed.
    line: Vec<u8>,
    pos: usize,
    /// Bytes and lines read so far.
    bytes: u64,
    lines: u64,
    max_bytes: u64,
    max_line: usize,
    max_elements: usize,
    /// `v`, `vt`, `vn`, faces (`f` and `l`), triangles after fan triangulation.
    counts: [usize; 5],
    /// Why the file was refused; the reader then sees only a read error.
    refusal: Option<String>,
}

const WHAT: [&str; 5] = [
    "vertices",
    "texture coordinates",
    "normals",
    "faces",
    "triangles",
];

impl<R: BufRead> ObjGuard<R> {
    pub fn new(inner: R, limits: &Limits) -> Self {
        ObjGuard {
            inner,
            line: Vec::new(),
            pos: 0,
            bytes: 0,
            lines: 0,
            max_bytes: limits.max_obj_bytes,
            max_line: limits.max_obj_line,
            max_elements: limits.max_obj_elements,
            counts: [0; 5],
            refusal: None,
        }
    }

    /// Why the file was refused, if it was: the reason of the reader's read error.
    pub fn refusal(&self) -> Option<&str> {
        self.refusal.as_deref()
    }

    fn refuse(&mut self, reason: String) -> io::Error {
        let e = io::Error::new(io::ErrorKind::InvalidData, reason.clone());
        self.refusal = Some(reason);
        e
    }

    /// Reads the next line into `line` (empty at the end of the file), within the limits.
    fn next_line(&mut self) -> io::Result<()> {
        if let Some(r) = &self.refusal {
            return Err(io::Error::new(io::ErrorKind::InvalidData, r.clone()));
        }
        self.line.clear();
        self.pos = 0;
        // One byte more than a line may have: enough to tell that it is too long.
        let cap = self.max_line as u64 + 1;
        let n = (&mut self.inner)
            .take(cap)
            .read_until(b'\n', &mut self.line)?;
        self.bytes += n as u64;
        if n == 0 {
            return Ok(());
        }
        self.lines += 1;
        if self.bytes > self.max_bytes {
            let max = self.max_bytes;
            return Err(self.refuse(format!("the file is larger than {max} bytes")));
        }
        let body = self.line.strip_suffix(b"\n").unwrap_or(&self.line);
        if body.len() > self.max_line {
            let (line, max) = (self.lines, self.max_line);
            return Err(self.refuse(format!("line {line} is longer than {max} bytes")));
        }
        self.count()
    }

    /// Counts the elements of the current line, split into words as the OBJ reader splits it
    /// (Unicode whitespace; a line that is not UTF-8 is an error of the reader's).
    fn count(&mut self) -> io::Result<()> {
        let Ok(text) = std::str::from_utf8(&self.line) else {
            return Ok(());
        };
        let mut words = text.split_whitespace();
        let kind = match words.next() {
            Some("v") => 0,
            Some("vt") => 1,
            Some("vn") => 2,
            Some("f" | "l") => 3,
            _ => return Ok(()),
        };
        let added = [
            (kind, 1),
            (
                4,
                if kind == 3 {
                    words.count().saturating_sub(2)
                } else {
                    0
                },
            ),
        ];
        for (k, n) in added {
            self.counts[k] += n;
            if self.counts[k] > self.max_elements {
                let max = self.max_elements;
                return Err(self.refuse(format!("more than {max} {}", WHAT[k])));
            }
        }
        Ok(())
    }
}

impl<R: BufRead> Read for ObjGuard<R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let avail = self.fill_buf()?;
        let n = avail.len().min(buf.len());
        buf[..n].copy_from_slice(&avail[..n]);
        self.consume(n);
        Ok(n)
    }
}

impl<R: BufRead> BufRead for ObjGuard<R> {
    fn fill_buf(&mut self) -> io::Result<&[u8]> {
        if self.pos == self.line.len() {
            self.next_line()?;
        }
        Ok(&self.line[self.pos..])
    }

    fn consume(&mut self, amt: usize) {
        self.pos = (self.pos + amt).min(self.line.len());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits(max_bytes: u64, max_line: usize, max_elements: usize) -> Limits {
        Limits {
            max_obj_bytes: max_bytes,
            max_obj_line: max_line,
            max_obj_elements: max_elements,
            ..Limits::default()
        }
    }

    /// Reads all of `src` through the guard as tobj does (`lines()`); the refusal, if any.
    fn read_all(src: &[u8], l: &Limits) -> Result<Vec<String>, String> {
        let mut g = ObjGuard::new(src, l);
        let lines: io::Result<Vec<String>> = (&mut g).lines().collect();
        match lines {
            Ok(v) => {
                assert!(g.refusal().is_none());
                Ok(v)
            }
            Err(e) => {
                assert_eq!(Some(e.to_string().as_str()), g.refusal());
                Err(e.to_string())
            }
        }
    }

    #[test]
    fn passes_the_file_through_unchanged() {
        let src = b"v 0 0 0\r\nv 1 0 0\n\nv 0 1 0\nf 1 2 3\n# end";
        let got = read_all(src, &limits(100, 10, 10)).unwrap();
        assert_eq!(
            got,
            ["v 0 0 0", "v 1 0 0", "", "v 0 1 0", "f 1 2 3", "# end"]
        );
        // Through `read` as well as `fill_buf`.
        let mut out = Vec::new();
        ObjGuard::new(&src[..], &limits(100, 10, 10))
            .read_to_end(&mut out)
            .unwrap();
        assert_eq!(out, src);
    }

    #[test]
    fn a_line_may_have_exactly_the_limit() {
        assert!(read_all(b"# 4567890\n", &limits(100, 9, 10)).is_ok());
        assert!(read_all(b"# 4567890", &limits(100, 9, 10)).is_ok());
        assert_eq!(
            read_all(b"v 0 0 0\n# 45678901\n", &limits(100, 9, 10)),
            Err("line 2 is longer than 9 bytes".into())
        );
        // A line of zeros with no end is refused after the limit, not read to its end.
        let zeros = io::BufReader::new(io::repeat(0));
        let mut g = ObjGuard::new(zeros, &limits(u64::MAX, 1000, 10));
        assert!(g.fill_buf().is_err());
        assert_eq!(g.bytes, 1001);
    }

    #[test]
    fn the_file_size_is_limited() {
        assert!(read_all(b"# 3\n# 7\n", &limits(8, 9, 10)).is_ok());
        assert_eq!(
            read_all(b"# 3\n# 7\n#", &limits(8, 9, 10)),
            Err("the file is larger than 8 bytes".into())
        );
    }

    #[test]
    fn elements_are_counted_before_they_are_read() {
        let l = limits(1000, 100, 3);
        assert!(read_all(b"v 0 0 0\nv 1 1 1\nv 2 2 2\nvt 0 0\nvn 0 0 1\n", &l).is_ok());
        assert_eq!(
            read_all(b"v 0 0 0\nv 1 1 1\nv 2 2 2\n v  3 3 3\n", &l),
            Err("more than 3 vertices".into())
        );
        assert_eq!(
            read_all(b"vt 0 0\nvt 0 0\nvt 0 0\nvt 0 0\n", &l),
            Err("more than 3 texture coordinates".into())
        );
        assert_eq!(
            read_all(b"vn 0 0 1\nvn 0 0 1\nvn 0 0 1\nvn 0 0 1\n", &l),
            Err("more than 3 normals".into())
        );
        // Faces and lines both count as faces; a pentagon is 3 triangles.
        assert_eq!(
            read_all(b"f 1 2 3\nl 1 2\nf 1\nf 1 2 3\n", &l),
            Err("more than 3 faces".into())
        );
        assert!(read_all(b"f 1 2 3 4 5\n", &l).is_ok());
        assert_eq!(
            read_all(b"f 1 2 3 4 5 6\n", &l),
            Err("more than 3 triangles".into())
        );
        // Split as the reader splits (a no-break space or a vertical tab is whitespace to it).
        assert_eq!(
            read_all(
                "v 0 0 0\nv\u{a0}1 1 1\nv\u{b}2 2 2\nv\t3 3 3\n".as_bytes(),
                &l
            ),
            Err("more than 3 vertices".into())
        );
        // Words that merely start like an element are not elements.
        assert!(read_all(b"vp 1\nvv 1\nfo 1\n#v\nvp 1\n", &l).is_ok());
    }
}
