//! Groups of adjacent blocks: maximal runs of one state along the ring or the drag chain,
//! and the tie rule that picks the largest.

use crate::model::BlockName;
use std::fmt;

/// A run of adjacent blocks, in the order they are met along the ring or chain.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Group {
    pub blocks: Vec<BlockName>,
}

impl Group {
    pub fn len(&self) -> usize {
        self.blocks.len()
    }

    pub fn is_empty(&self) -> bool {
        self.blocks.is_empty()
    }

    pub fn contains(&self, block: BlockName) -> bool {
        self.blocks.contains(&block)
    }
}

impl fmt::Display for Group {
    /// `C_F` for one block, `L_C..R_F` for a run.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (self.blocks.first(), self.blocks.last()) {
            (Some(first), Some(last)) if first == last => write!(f, "{first}"),
            (Some(first), Some(last)) => write!(f, "{first}..{last}"),
            _ => write!(f, "(none)"),
        }
    }
}

/// Whether the blocks form a closed ring or an open chain.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Topology {
    Ring,
    Chain,
}

/// The maximal runs of blocks of `order` for which `is_member` holds. In a ring a run may wrap
/// from the end to the start; a ring whose blocks are all members is one run from `order[0]`.
pub fn groups(
    order: &[BlockName],
    topology: Topology,
    is_member: impl Fn(BlockName) -> bool,
) -> Vec<Group> {
    let members: Vec<bool> = order.iter().map(|&block| is_member(block)).collect();
    let count = order.len();
    // Start scanning just after a non-member so no run is cut in two by the wrap.
    let scan_start = match topology {
        Topology::Chain => 0,
        Topology::Ring => match members.iter().position(|&member| !member) {
            Some(non_member) => non_member + 1,
            None => {
                return vec![Group {
                    blocks: order.to_vec(),
                }];
            }
        },
    };
    let mut found = Vec::new();
    let mut current = Vec::new();
    for step in 0..count {
        let position = (scan_start + step) % count;
        if members[position] {
            current.push(order[position]);
        } else if !current.is_empty() {
            found.push(Group {
                blocks: std::mem::take(&mut current),
            });
        }
    }
    if !current.is_empty() {
        found.push(Group { blocks: current });
    }
    found
}

/// The largest group; ties go to the group that contains `C_F`, otherwise to the group whose
/// first block comes first in `order`. `None` when no block is a member.
pub fn largest_group(
    order: &[BlockName],
    topology: Topology,
    is_member: impl Fn(BlockName) -> bool,
) -> Option<Group> {
    let position_in_order = |block: BlockName| order.iter().position(|&b| b == block);
    groups(order, topology, is_member)
        .into_iter()
        .min_by_key(|group| {
            let first_position = group.blocks.first().and_then(|&b| position_in_order(b));
            (
                std::cmp::Reverse(group.len()),
                !group.contains(BlockName::C_F),
                first_position,
            )
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(group: &Group) -> Vec<String> {
        group.blocks.iter().map(|b| b.to_string()).collect()
    }

    fn member_of(blocks: &[BlockName]) -> impl Fn(BlockName) -> bool + '_ {
        move |block| blocks.contains(&block)
    }

    #[test]
    fn ring_runs_wrap_around() {
        use BlockName as B;
        let free = [B::L_C, B::L_F, B::C_F, B::R_F, B::R_R];
        let found = groups(&B::RING, Topology::Ring, member_of(&free));
        let found: Vec<Vec<String>> = found.iter().map(names).collect();
        assert_eq!(found, [vec!["R_R"], vec!["L_C", "L_F", "C_F", "R_F"]]);
    }

    #[test]
    fn chain_runs_do_not_wrap() {
        use BlockName as B;
        let free = [B::L_C, B::R_C];
        let found = groups(&B::DRAG_CHAIN, Topology::Chain, member_of(&free));
        assert_eq!(found.len(), 2);
        let all = groups(&B::DRAG_CHAIN, Topology::Chain, |_| true);
        assert_eq!(names(&all[0]), ["L_C", "L_F", "C_F", "R_F", "R_C"]);
    }

    #[test]
    fn whole_ring_is_one_group_from_c_f() {
        let group = largest_group(&BlockName::RING, Topology::Ring, |_| true).expect("all");
        assert_eq!(group.blocks, BlockName::RING);
        assert_eq!(
            largest_group(&BlockName::RING, Topology::Ring, |_| false),
            None
        );
    }

    #[test]
    fn tie_prefers_the_group_with_c_f() {
        use BlockName as B;
        // Two runs of two: R_C..R_R and L_F..C_F (wrapping); the one with C_F wins although
        // R_C comes earlier in the ring than L_F.
        let members = [B::R_C, B::R_R, B::L_F, B::C_F];
        let group = largest_group(&B::RING, Topology::Ring, member_of(&members)).expect("some");
        assert_eq!(names(&group), ["L_F", "C_F"]);
        // In the chain: L_C alone vs C_F alone: C_F wins.
        let members = [B::L_C, B::C_F, B::R_C];
        let group = largest_group(&B::DRAG_CHAIN, Topology::Chain, member_of(&members));
        assert_eq!(group.map(|g| names(&g)), Some(vec!["C_F".to_owned()]));
    }

    #[test]
    fn tie_without_c_f_goes_to_the_earliest_first_block() {
        use BlockName as B;
        // R_F..R_C and C_R..L_R, neither holds C_F: R_F comes first in the ring.
        let members = [B::C_R, B::L_R, B::R_F, B::R_C];
        let group = largest_group(&B::RING, Topology::Ring, member_of(&members)).expect("some");
        assert_eq!(names(&group), ["R_F", "R_C"]);
        // In the chain: L_C alone vs R_C alone: L_C comes first.
        let members = [B::L_C, B::R_C];
        let group = largest_group(&B::DRAG_CHAIN, Topology::Chain, member_of(&members));
        assert_eq!(group.map(|g| names(&g)), Some(vec!["L_C".to_owned()]));
    }

    #[test]
    fn larger_beats_c_f() {
        use BlockName as B;
        let members = [B::C_F, B::R_C, B::R_R, B::C_R];
        let group = largest_group(&B::RING, Topology::Ring, member_of(&members)).expect("some");
        assert_eq!(names(&group), ["R_C", "R_R", "C_R"]);
        assert_eq!(group.to_string(), "R_C..C_R");
    }
}
