//! Unit tests of the flight record.

use super::*;

/// A record with `n` samples whose every value differs (so a swapped field would show).
fn numbered(n: usize) -> FlightRecord {
    let mut r = FlightRecord::default();
    for (i, spec) in FIELDS.iter().enumerate() {
        let column = match spec.kind {
            FieldKind::Float => OwnedColumn::Float {
                flat: (0..n * spec.width).map(|k| (i * 1000 + k) as f64).collect(),
                width: spec.width,
            },
            FieldKind::Bool => OwnedColumn::Bool((0..n).map(|k| k % 2 == 1).collect()),
        };
        assert!(r.set_column(i, column), "{}", spec.name);
    }
    r
}

#[test]
fn with_capacity_reserves_every_field_and_is_empty() {
    let mut r = FlightRecord::with_capacity(37);
    assert!(r.is_empty());
    assert_eq!(r, FlightRecord::default());
    // filling every field up to the capacity keeps each buffer where it is
    let before: Vec<*const u8> = r.columns().iter().map(column_ptr).collect();
    let full = numbered(37);
    for (i, column) in full.columns().iter().enumerate() {
        for k in 0..column.len() {
            let value = match column {
                Column::Float { flat, width } => Value::Floats(&flat[k * width..(k + 1) * width]),
                Column::Bool(b) => Value::Bool(b[k]),
            };
            assert!(r.push(i, value));
        }
    }
    assert_eq!(r, full);
    let after: Vec<*const u8> = r.columns().iter().map(column_ptr).collect();
    assert_eq!(before, after, "a field reallocated below its capacity");
}

fn column_ptr(c: &Column<'_>) -> *const u8 {
    match c {
        Column::Float { flat, .. } => flat.as_ptr().cast(),
        Column::Bool(b) => b.as_ptr().cast(),
    }
}

#[test]
fn fields_cover_every_struct_field_once() {
    // the serde view of the struct is independent of the macro's FIELDS table
    let value = serde_json::to_value(FlightRecord::default()).unwrap();
    let keys: Vec<&String> = value.as_object().unwrap().keys().collect();
    assert_eq!(keys.len(), FIELD_COUNT);
    let mut names: Vec<&str> = FIELDS.iter().map(|f| f.name).collect();
    names.sort_unstable();
    names.dedup();
    assert_eq!(names.len(), FIELD_COUNT, "a field is declared twice");
    for k in keys {
        assert!(field_index(k).is_some(), "{k} is not in FIELDS");
    }
}

#[test]
fn widths_and_kinds_match_the_struct() {
    let r = numbered(3);
    let value = serde_json::to_value(&r).unwrap();
    for spec in &FIELDS {
        let rows = value[spec.name].as_array().unwrap();
        assert_eq!(rows.len(), 3, "{}", spec.name);
        match (&rows[0], spec.kind) {
            (serde_json::Value::Array(a), FieldKind::Float) => {
                assert_eq!(a.len(), spec.width, "{}", spec.name);
                assert!(spec.width > 1);
            }
            (serde_json::Value::Number(_), FieldKind::Float) => assert_eq!(spec.width, 1),
            (serde_json::Value::Bool(_), FieldKind::Bool) => assert_eq!(spec.width, 1),
            (v, k) => panic!("{}: {v} is not {k:?}", spec.name),
        }
    }
    assert_eq!(r.throttle[0].len(), ROTORS);
    assert_eq!(FIELDS[field_index("throttle").unwrap()].width, ROTORS);
}

#[test]
fn columns_round_trip_and_reject_wrong_shapes() {
    let r = numbered(4);
    assert_eq!(r.len(), 4);
    r.check_lengths().unwrap();
    let mut back = FlightRecord::default();
    for (i, c) in r.clone().into_columns().into_iter().enumerate() {
        assert!(back.set_column(i, c));
    }
    assert_eq!(back, r);
    let p = field_index("position").unwrap();
    let wrong = OwnedColumn::Float {
        flat: vec![0.0; 8],
        width: 4,
    };
    assert!(!back.set_column(p, wrong));
    assert!(!back.set_column(p, OwnedColumn::Bool(vec![true])));
    assert!(!back.set_column(FIELD_COUNT, OwnedColumn::Bool(vec![])));
    assert_eq!(back, r);
    assert_eq!(r.rows(1..3).len(), 2);
    assert_eq!(r.rows(1..3).position[0], r.position[1]);
    assert_eq!(r.rows(3..99).len(), 1);
}

#[test]
fn checks_name_the_field() {
    let mut r = numbered(2);
    r.soc.pop();
    let e = r.check_lengths().unwrap_err().to_string();
    assert!(e.contains("record.soc.len()"), "{e}");
    let mut r = numbered(2);
    r.position[1][2] = f64::NAN;
    let e = r.check_finite().unwrap_err().to_string();
    assert!(e.contains("record.position[1][2]"), "{e}");
    let mut r = numbered(2);
    r.battery_ocv[1] = f64::INFINITY;
    let e = r.check_finite().unwrap_err().to_string();
    assert!(e.contains("record.battery_ocv[1]"), "{e}");
}

#[test]
fn message_layouts_start_with_t_and_cover_every_field_once() {
    let mut seen = [0usize; FIELD_COUNT];
    for topic in Topic::ALL {
        let fields = message_fields(topic);
        if topic.is_record() {
            assert_eq!(fields[0], TIME_FIELD, "{topic:?}");
            for &i in &fields[1..] {
                seen[i] += 1;
            }
        } else {
            assert!(fields.is_empty());
        }
    }
    seen[TIME_FIELD] += 1;
    assert!(seen.iter().all(|&c| c == 1), "{seen:?}");
}
