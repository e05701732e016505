//! The small language of objectives, constraints, events and filters used by `study rank`,
//! `study envelope` and `study sensitivity`.
//!
//! ```text
//! objective  := term
//! constraint := term CMP NUMBER                 e.g.  P(not completed) <= 0.01
//! term       := P(event) | mean(COLUMN) | COLUMN      (a bare column is its mean)
//! event      := disj
//! disj       := conj { "or" conj }
//! conj       := unary { "and" unary }
//! unary      := "not" unary | "(" event ")" | NAME [CMP NUMBER]
//! CMP        := <= | < | >= | > | == | !=
//! ```
//!
//! A bare NAME in an event is an outcome (a value of the `outcome` column, e.g. `completed`,
//! `slack`) when some row has it, else a flag column (`slack`), else an outcome no row has (a
//! warning says so). `NAME CMP NUMBER` compares a numeric column (`total_impulse_n_s > 4e4`,
//! `initial.alpha_rad >= 0`); a null value compares false. Column names may be written as
//! dotted parameter keys. A probability is over all rows of its group (failed cases count);
//! a mean is over the rows where the column has a value.

use super::frame::Frame;
use crate::InputError;
use anyhow::Result;

/// A comparison operator.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cmp {
    /// `<=`
    Le,
    /// `<`
    Lt,
    /// `>=`
    Ge,
    /// `>`
    Gt,
    /// `==`
    Eq,
    /// `!=`
    Ne,
}

impl Cmp {
    /// Applies the operator.
    pub fn holds(self, a: f64, b: f64) -> bool {
        match self {
            Cmp::Le => a <= b,
            Cmp::Lt => a < b,
            Cmp::Ge => a >= b,
            Cmp::Gt => a > b,
            Cmp::Eq => a == b,
            Cmp::Ne => a != b,
        }
    }
    /// As written.
    pub fn as_str(self) -> &'static str {
        match self {
            Cmp::Le => "<=",
            Cmp::Lt => "<",
            Cmp::Ge => ">=",
            Cmp::Gt => ">",
            Cmp::Eq => "==",
            Cmp::Ne => "!=",
        }
    }
    /// True for `<=`/`<` (an upper limit).
    pub fn is_upper(self) -> bool {
        matches!(self, Cmp::Le | Cmp::Lt)
    }
}

/// An event: a yes/no property of one row.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// An outcome name or a flag column.
    Name(String),
    /// A numeric column compared with a number.
    Compare(String, Cmp, f64),
    /// Negation.
    Not(Box<Event>),
    /// Both.
    And(Box<Event>, Box<Event>),
    /// Either.
    Or(Box<Event>, Box<Event>),
}

/// A quantity of a group of rows.
#[derive(Debug, Clone, PartialEq)]
pub enum Term {
    /// P(event) over all rows of the group.
    Probability(Event),
    /// Mean of a column over the rows where it has a value.
    Mean(String),
}

/// `term CMP limit`.
#[derive(Debug, Clone, PartialEq)]
pub struct Constraint {
    /// The constrained quantity.
    pub term: Term,
    /// The operator (`==`/`!=` are refused).
    pub op: Cmp,
    /// The limit.
    pub limit: f64,
    /// The text as given.
    pub text: String,
}

#[derive(Debug, Clone, PartialEq)]
enum Tok {
    Name(String),
    Num(f64),
    Op(Cmp),
    Open,
    Close,
}

fn bad(text: &str, why: impl std::fmt::Display) -> anyhow::Error {
    InputError(format!(
        "expression `{text}`: {why} (grammar: P(event), mean(column), column; events: not, and, \
         or, parentheses, outcome names, flag columns, column <op> number; see docs/study-spec.md)"
    ))
    .into()
}

fn lex(text: &str) -> Result<Vec<Tok>> {
    let b: Vec<char> = text.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        let next = b.get(i + 1).copied();
        let starts_number = c.is_ascii_digit()
            || (c == '.' && next.is_some_and(|d| d.is_ascii_digit()))
            || ((c == '-' || c == '+')
                && next.is_some_and(|d| d.is_ascii_digit() || d == '.')
                && !matches!(
                    out.last(),
                    Some(Tok::Num(_)) | Some(Tok::Name(_)) | Some(Tok::Close)
                ));
        if c.is_whitespace() {
            i += 1;
        } else if c == '(' || c == ')' {
            out.push(if c == '(' { Tok::Open } else { Tok::Close });
            i += 1;
        } else if let Some((op, len)) = operator(c, next) {
            out.push(Tok::Op(op));
            i += len;
        } else if starts_number {
            let start = i;
            i += 1;
            while i < b.len()
                && (b[i].is_ascii_alphanumeric()
                    || b[i] == '.'
                    || ((b[i] == '-' || b[i] == '+') && matches!(b[i - 1], 'e' | 'E')))
            {
                i += 1;
            }
            let s: String = b[start..i].iter().collect();
            let v: f64 = s
                .parse()
                .map_err(|_| bad(text, format!("`{s}` is not a number")))?;
            out.push(Tok::Num(v));
        } else if c.is_ascii_alphabetic() || c == '_' {
            let start = i;
            while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == '_' || b[i] == '.') {
                i += 1;
            }
            out.push(Tok::Name(b[start..i].iter().collect()));
        } else {
            return Err(bad(text, format!("unexpected character `{c}`")));
        }
    }
    Ok(out)
}

fn operator(c: char, next: Option<char>) -> Option<(Cmp, usize)> {
    match (c, next) {
        ('<', Some('=')) => Some((Cmp::Le, 2)),
        ('>', Some('=')) => Some((Cmp::Ge, 2)),
        ('=', Some('=')) => Some((Cmp::Eq, 2)),
        ('!', Some('=')) => Some((Cmp::Ne, 2)),
        ('<', _) => Some((Cmp::Lt, 1)),
        ('>', _) => Some((Cmp::Gt, 1)),
        _ => None,
    }
}

struct Parser<'a> {
    toks: Vec<Tok>,
    pos: usize,
    text: &'a str,
}

impl Parser<'_> {
    fn peek(&self) -> Option<&Tok> {
        self.toks.get(self.pos)
    }
    fn next(&mut self) -> Option<Tok> {
        let t = self.toks.get(self.pos).cloned();
        self.pos += 1;
        t
    }
    fn keyword(&mut self, word: &str) -> bool {
        if matches!(self.peek(), Some(Tok::Name(n)) if n == word) {
            self.pos += 1;
            true
        } else {
            false
        }
    }
    fn expect(&mut self, want: Tok, what: &str) -> Result<()> {
        match self.next() {
            Some(t) if t == want => Ok(()),
            _ => Err(bad(self.text, format!("expected {what}"))),
        }
    }
    fn event(&mut self) -> Result<Event> {
        let mut e = self.conj()?;
        while self.keyword("or") {
            e = Event::Or(Box::new(e), Box::new(self.conj()?));
        }
        Ok(e)
    }
    fn conj(&mut self) -> Result<Event> {
        let mut e = self.unary()?;
        while self.keyword("and") {
            e = Event::And(Box::new(e), Box::new(self.unary()?));
        }
        Ok(e)
    }
    fn unary(&mut self) -> Result<Event> {
        if self.keyword("not") {
            return Ok(Event::Not(Box::new(self.unary()?)));
        }
        match self.next() {
            Some(Tok::Open) => {
                let e = self.event()?;
                self.expect(Tok::Close, "`)`")?;
                Ok(e)
            }
            Some(Tok::Name(n)) => match self.peek() {
                Some(Tok::Op(op)) => {
                    let op = *op;
                    self.pos += 1;
                    match self.next() {
                        Some(Tok::Num(v)) => Ok(Event::Compare(n, op, v)),
                        _ => Err(bad(
                            self.text,
                            format!("expected a number after `{n} {}`", op.as_str()),
                        )),
                    }
                }
                _ => Ok(Event::Name(n)),
            },
            _ => Err(bad(self.text, "expected an outcome, a column or `(`")),
        }
    }
    fn term(&mut self) -> Result<Term> {
        match (self.toks.get(self.pos), self.toks.get(self.pos + 1)) {
            (Some(Tok::Name(f)), Some(Tok::Open)) if f == "P" || f == "mean" => {
                let f = f.clone();
                self.pos += 2;
                let t = if f == "P" {
                    Term::Probability(self.event()?)
                } else {
                    match self.next() {
                        Some(Tok::Name(c)) => Term::Mean(c),
                        _ => return Err(bad(self.text, "expected a column inside mean( )")),
                    }
                };
                self.expect(Tok::Close, "`)`")?;
                Ok(t)
            }
            (Some(Tok::Name(c)), _) => {
                let c = c.clone();
                self.pos += 1;
                Ok(Term::Mean(c))
            }
            _ => Err(bad(
                self.text,
                "expected P(event), mean(column) or a column",
            )),
        }
    }
    fn done(&self) -> Result<()> {
        match self.peek() {
            None => Ok(()),
            Some(t) => Err(bad(self.text, format!("unexpected `{t:?}` after the end"))),
        }
    }
}

fn parser(text: &str) -> Result<Parser<'_>> {
    Ok(Parser {
        toks: lex(text)?,
        pos: 0,
        text,
    })
}

/// Parses an objective (`mean(total_impulse_n_s)`, `total_impulse_n_s`, `P(slack)`).
pub fn parse_term(text: &str) -> Result<Term> {
    let mut p = parser(text)?;
    let t = p.term()?;
    p.done()?;
    Ok(t)
}

/// Parses a constraint (`P(not completed) <= 0.01`, `mean(retrieval_time_s) < 45000`).
pub fn parse_constraint(text: &str) -> Result<Constraint> {
    let mut p = parser(text)?;
    let term = p.term()?;
    let op = match p.next() {
        Some(Tok::Op(op @ (Cmp::Le | Cmp::Lt | Cmp::Ge | Cmp::Gt))) => op,
        _ => return Err(bad(text, "expected <=, <, >= or > after the quantity")),
    };
    let limit = match p.next() {
        Some(Tok::Num(v)) if v.is_finite() => v,
        _ => return Err(bad(text, "expected a number as the limit")),
    };
    p.done()?;
    if matches!(term, Term::Probability(_)) && !(0.0..=1.0).contains(&limit) {
        return Err(bad(text, "a probability's limit must be in [0, 1]"));
    }
    Ok(Constraint {
        term,
        op,
        limit,
        text: text.trim().to_string(),
    })
}

/// Parses an event (`not completed`, `slack or total_impulse_n_s > 4e4`).
pub fn parse_event(text: &str) -> Result<Event> {
    let mut p = parser(text)?;
    let e = p.event()?;
    p.done()?;
    Ok(e)
}

impl Event {
    /// Whether each row of the frame has the event. Warnings (an outcome no row has) go to
    /// `warn`.
    pub fn mask(&self, f: &Frame, warn: &mut Vec<String>) -> Result<Vec<bool>> {
        Ok(match self {
            Event::Name(n) => name_mask(n, f, warn)?,
            Event::Compare(c, op, v) => f
                .numeric(c)?
                .into_iter()
                .map(|x| x.is_some_and(|x| op.holds(x, *v)))
                .collect(),
            Event::Not(e) => e.mask(f, warn)?.into_iter().map(|b| !b).collect(),
            Event::And(a, b) => zip(a.mask(f, warn)?, b.mask(f, warn)?, |x, y| x && y),
            Event::Or(a, b) => zip(a.mask(f, warn)?, b.mask(f, warn)?, |x, y| x || y),
        })
    }
}

fn zip(a: Vec<bool>, b: Vec<bool>, op: impl Fn(bool, bool) -> bool) -> Vec<bool> {
    a.into_iter().zip(b).map(|(x, y)| op(x, y)).collect()
}

fn name_mask(n: &str, f: &Frame, warn: &mut Vec<String>) -> Result<Vec<bool>> {
    use super::dataset::Cell;
    let outcomes = f.outcomes();
    if outcomes.iter().any(|o| o == n) || !f.is_bool(n) {
        if !outcomes.iter().any(|o| o == n) {
            if f.resolve(n).is_some() {
                return Err(InputError(format!(
                    "`{n}` is a column but not a flag: compare it with a number (`{n} > 0`)"
                ))
                .into());
            }
            warn.push(format!(
                "`{n}` is no outcome of any row (outcomes in the data: {}) and no flag column",
                outcomes.join(", ")
            ));
        }
        let col = f.column("outcome")?;
        return Ok(col
            .iter()
            .map(|c| matches!(c, Cell::S(s) if s == n))
            .collect());
    }
    Ok(f.column(n)?
        .iter()
        .map(|c| matches!(c, Cell::B(true)))
        .collect())
}

impl std::fmt::Display for Event {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Event::Name(n) => write!(f, "{n}"),
            Event::Compare(c, op, v) => write!(f, "{c} {} {v}", op.as_str()),
            Event::Not(e) => write!(f, "not {e}"),
            Event::And(a, b) => write!(f, "({a} and {b})"),
            Event::Or(a, b) => write!(f, "({a} or {b})"),
        }
    }
}

impl std::fmt::Display for Term {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Term::Probability(e) => write!(f, "P({e})"),
            Term::Mean(c) => write!(f, "mean({c})"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::dataset::Cell;

    fn frame() -> Frame {
        let s = |v: &str| Cell::S(v.into());
        Frame::from_columns(
            vec!["outcome".into(), "slack".into(), "total_impulse_n_s".into()],
            vec![
                vec![s("completed"), s("slack"), s("failed"), s("completed")],
                vec![Cell::B(false), Cell::B(true), Cell::Null, Cell::B(false)],
                vec![
                    Cell::F(1e4f64.to_bits()),
                    Cell::F(5e4f64.to_bits()),
                    Cell::Null,
                    Cell::F(3e4f64.to_bits()),
                ],
            ],
        )
    }

    #[test]
    fn parses_the_documented_forms() {
        let c = parse_constraint("P(not completed) <= 0.01").unwrap();
        assert_eq!(
            c.term,
            Term::Probability(Event::Not(Box::new(Event::Name("completed".into()))))
        );
        assert_eq!((c.op, c.limit), (Cmp::Le, 0.01));
        assert_eq!(
            parse_term("total_impulse_n_s").unwrap(),
            Term::Mean("total_impulse_n_s".into())
        );
        assert_eq!(
            parse_term("mean(retrieval_time_s)").unwrap(),
            Term::Mean("retrieval_time_s".into())
        );
        let e = parse_event("slack or initial.alpha_rad >= -0.1e-1").unwrap();
        assert_eq!(
            e,
            Event::Or(
                Box::new(Event::Name("slack".into())),
                Box::new(Event::Compare("initial.alpha_rad".into(), Cmp::Ge, -0.01))
            )
        );
        // `and` binds tighter than `or`.
        let e = parse_event("a or b and c").unwrap();
        assert!(matches!(e, Event::Or(_, _)));
    }

    #[test]
    fn refuses_malformed_text_with_the_grammar() {
        for t in [
            "P(not completed) <= ",
            "P(not completed) == 0.1",
            "P(completed) <= 2",
            "P(not completed",
            "mean(3)",
            "P(x) <= 0.1 extra",
            "P(a $ b) <= 0.1",
        ] {
            let e = parse_constraint(t).unwrap_err().to_string();
            assert!(e.contains("grammar"), "{t}: {e}");
        }
    }

    #[test]
    fn masks_count_failed_rows_and_nulls_compare_false() {
        let f = frame();
        let mut w = Vec::new();
        let m = parse_event("not completed")
            .unwrap()
            .mask(&f, &mut w)
            .unwrap();
        assert_eq!(m, vec![false, true, true, false]);
        let m = parse_event("total_impulse_n_s > 2e4")
            .unwrap()
            .mask(&f, &mut w)
            .unwrap();
        assert_eq!(m, vec![false, true, false, true]);
        let m = parse_event("slack and not failed")
            .unwrap()
            .mask(&f, &mut w)
            .unwrap();
        assert_eq!(m, vec![false, true, false, false]);
        assert!(w.is_empty());
        let m = parse_event("timeout").unwrap().mask(&f, &mut w).unwrap();
        assert_eq!(m, vec![false; 4]);
        assert_eq!(w.len(), 1, "an outcome no row has is warned about");
        assert!(parse_event("total_impulse_n_s")
            .unwrap()
            .mask(&f, &mut w)
            .is_err());
    }
}
