//! The report's figures, each a [`Figure`](super::figure::Figure) `const` in a module here that
//! lists its figures in its own `FIGURES`. Adding a figure to a module is a change to that file
//! alone; a new module is its file plus its name in `figure_modules!` below.

use super::figure::Figure;

/// Declares the figure modules and [`FIGURES`]: every module's `FIGURES` (its figures), all of
/// them ordered by id, which is the page order.
macro_rules! figure_modules {
    ($($module:ident),* $(,)?) => {
        $(pub mod $module;)*

        /// Every figure the report draws, in page order (by id).
        pub static FIGURES: std::sync::LazyLock<Vec<&'static Figure>> =
            std::sync::LazyLock::new(|| {
                let mut all: Vec<&'static Figure> = Vec::new();
                $(all.extend_from_slice($module::FIGURES);)*
                all.sort_by_key(|f| f.id);
                all
            });
    };
}

figure_modules!(
    arena,
    aux_losses,
    biology,
    fwqp,
    gradients,
    learning,
    performance,
    representation,
    strategy,
);

#[cfg(test)]
mod tests {
    use super::FIGURES;

    #[test]
    fn every_figure_is_listed_once_in_page_order_with_its_own_table_names() {
        let ids: Vec<&str> = FIGURES.iter().map(|f| f.id).collect();
        assert_eq!(
            ids,
            [
                "fig01", "fig02", "fig03", "fig04", "fig05", "fig07", "fig08", "fig11", "fig12",
                "fig13", "fig14", "fig15", "fig16"
            ]
        );
        let mut names: Vec<&str> = FIGURES
            .iter()
            .flat_map(|f| f.tables())
            .map(|d| d.name)
            .collect();
        let all = names.len();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), all, "a summary table name is used twice");
    }
}
