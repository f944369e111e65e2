//! A fixed value: takes no design dimension.

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Constant {
    value: f64,
}

impl Constant {
    pub fn new(value: f64) -> Self {
        Constant { value }
    }

    pub fn value(&self) -> f64 {
        self.value
    }
}
