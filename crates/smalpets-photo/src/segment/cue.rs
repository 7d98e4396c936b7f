//! What an object detector says about where the animal is, as a weight on the salient-object
//! prior: the networks mark whatever stands out, and beside a dog that is often the people
//! walking it, a rider, or the shoes a cat lies among. The detector's best animal box
//! keeps the prior where it is; away from that box, and more on the people, the prior is
//! damped, not zeroed, so that a box cut short (a tail, a leg behind a post) can still
//! be reached by the cut where colour and edges say so.

use smalpets_models::detect::{Detection, Kind};

use super::region::{PhotoBox, grown};

/// An animal box scoring below this is not trusted to place the animal. NanoDet's quality
/// scores for a clear animal are 0.4–0.7; below 0.3 its boxes on the DAVIS frames covered
/// a third of the dog or half the garden.
const ANIMAL_MIN: f32 = 0.3;
/// A person box scoring below this is ignored.
const PERSON_MIN: f32 = 0.3;
/// Share of the animal box's size added on each side before the prior is damped outside
/// it (the box often ends at the tail's root or the paws' tips).
const ANIMAL_MARGIN: f32 = 0.15;
/// The prior's factor outside the animal's grown box.
const AWAY: f32 = 0.3;
/// The prior's factor on a person, outside the animal's grown box.
const ON_PERSON: f32 = 0.15;

/// The detector's boxes that shape the prior.
#[derive(Clone, Debug, Default)]
pub struct Cue {
    /// The best animal box, grown by [`ANIMAL_MARGIN`].
    animal: Option<PhotoBox>,
    people: Vec<PhotoBox>,
}

impl Cue {
    /// The cue of `found` (the detector's boxes, best first, photo pixels) in a photo
    /// whose inside (within any frame) is `inside`.
    pub fn new(found: &[Detection], inside: PhotoBox) -> Self {
        let animal = found
            .iter()
            .find(|d| d.kind() == Kind::Animal && d.score >= ANIMAL_MIN)
            .map(|d| grown(d.bbox, ANIMAL_MARGIN, inside));
        let people = found
            .iter()
            .filter(|d| d.kind() == Kind::Person && d.score >= PERSON_MIN)
            .map(|d| d.bbox)
            .collect();
        Cue { animal, people }
    }

    /// Whether the detector placed the animal (so that a second large region is not taken
    /// for a second animal).
    pub fn one_animal(&self) -> bool {
        self.animal.is_some()
    }

    /// The prior's factor at photo point `(x, y)`. Without an animal box the people are
    /// not trusted either: on a DAVIS frame where the dog was half hidden, NanoDet boxed
    /// the dog itself as a person.
    pub fn weight(&self, x: f32, y: f32) -> f32 {
        let inside = |b: &PhotoBox| x >= b.0 && x < b.2 && y >= b.1 && y < b.3;
        match &self.animal {
            None => 1.0,
            Some(a) if inside(a) => 1.0,
            Some(_) if self.people.iter().any(inside) => ON_PERSON,
            Some(_) => AWAY,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PHOTO: PhotoBox = (0.0, 0.0, 400.0, 400.0);

    fn det(class: usize, score: f32, bbox: PhotoBox) -> Detection {
        Detection { class, score, bbox }
    }

    #[test]
    fn the_prior_is_kept_on_the_animal_and_damped_on_people_and_away_from_it() {
        // A dog (class 16) at 100..200, a person (0) at 180..300 overlapping it.
        let cue = Cue::new(
            &[
                det(16, 0.5, (100.0, 100.0, 200.0, 200.0)),
                det(0, 0.6, (180.0, 0.0, 300.0, 300.0)),
            ],
            PHOTO,
        );
        assert_eq!(cue.weight(150.0, 150.0), 1.0);
        // Within the dog's margin, on the person: still the dog's.
        assert_eq!(cue.weight(210.0, 150.0), 1.0);
        assert_eq!(cue.weight(260.0, 150.0), ON_PERSON);
        assert_eq!(cue.weight(20.0, 20.0), AWAY);
    }

    #[test]
    fn without_a_trusted_animal_box_the_prior_is_left_alone() {
        let weak = Cue::new(
            &[
                det(16, 0.2, (0.0, 0.0, 10.0, 10.0)),
                det(0, 0.5, (20.0, 20.0, 40.0, 40.0)),
            ],
            PHOTO,
        );
        assert!(!weak.one_animal());
        assert_eq!(weak.weight(5.0, 5.0), 1.0);
        assert_eq!(weak.weight(30.0, 30.0), 1.0);
        assert_eq!(weak.weight(90.0, 90.0), 1.0);
    }
}
