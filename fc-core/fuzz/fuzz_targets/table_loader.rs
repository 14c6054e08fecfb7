//! Arbitrary bytes as a table: no panic; a table that loads gives every point and program entry
//! and starts a controller.
#![no_main]

use fc_core::table::Table;
use fc_core::tick::Controller;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(table) = Table::load(data) else { return };
    for i in 0..table.points() {
        table.point(i).expect("a loaded table's points decode");
    }
    for i in 0..table.program_len() {
        table.program(i).expect("a loaded table's program decodes");
    }
    Controller::new(table).expect("a loaded table runs");
});
